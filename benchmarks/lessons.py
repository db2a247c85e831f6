"""Time every lesson and solution notebook as CI runs them (nbval, ``DYNOPT_LITE_FAST=1``), or in full mode.

Prints one row per notebook (seconds of its cells, kernel start-up included, from pytest's JUnit XML)
and the total wall time. In fast mode (the default, as CI runs them) the rows are compared with the
course's budgets: each notebook under 45 s, the whole set under 8 minutes on 2 cores. ``--full`` runs
the lessons without the flag, with every sweep and the project's default grids, so that the numbers the
lessons assert are checked in both modes; the budgets do not apply there. A measurement, not a test:
nothing here fails on a slow machine (the exit status is pytest's).

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/lessons.py              # fast mode, as CI
    PYTHONPATH=. python benchmarks/lessons.py --full       # full mode
    PYTHONPATH=. python benchmarks/lessons.py --full lessons/12_evaluation_of_formulations.ipynb
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

import common

ROOT = common.ROOT
NOTEBOOK_BUDGET_S = 45.0
TOTAL_BUDGET_S = 8 * 60.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="run without DYNOPT_LITE_FAST (every sweep, default grids)")
    parser.add_argument("paths", nargs="*", default=["lessons"], help="notebooks or directories (default: lessons)")
    arguments = parser.parse_args(argv)
    env = common.subprocess_env(pythonpath=False, CI="true", MPLBACKEND="Agg")
    print(common.stamp(), flush=True)
    if arguments.full:
        env.pop("DYNOPT_LITE_FAST", None)
    else:
        env["DYNOPT_LITE_FAST"] = "1"
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "lessons.xml"
        start = time.perf_counter()
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                "--nbval-lax",
                *arguments.paths,
                f"--junitxml={report}",
            ],
            check=False,
            cwd=ROOT,
            env=env,
        )
        wall = time.perf_counter() - start
        per_notebook = defaultdict(float)
        cells = defaultdict(int)
        failed = defaultdict(int)
        for case in ET.parse(report).getroot().iter("testcase"):
            name = case.get("classname") or case.get("file") or "?"
            per_notebook[name] += float(case.get("time", 0.0))
            cells[name] += 1
            failed[name] += any(child.tag in ("failure", "error") for child in case)
    mode = "full mode (no DYNOPT_LITE_FAST)" if arguments.full else "fast mode (DYNOPT_LITE_FAST=1)"
    width = max(map(len, per_notebook), default=10)
    budget = "" if arguments.full else f"  within {NOTEBOOK_BUDGET_S:.0f} s"
    print(f"\n{mode}\n{'notebook':{width}s}  cells  failed  seconds{budget}")
    for name in sorted(per_notebook):
        seconds = per_notebook[name]
        verdict = "" if arguments.full else f"  {'yes' if seconds < NOTEBOOK_BUDGET_S else 'NO'}"
        print(f"{name:{width}s}  {cells[name]:5d}  {failed[name]:6d}  {seconds:7.1f}{verdict}")
    total = (
        f"whole set {wall:.0f} s wall"
        if arguments.full
        else f"whole set {wall:.0f} s wall (budget {TOTAL_BUDGET_S:.0f} s: {'within' if wall < TOTAL_BUDGET_S else 'OVER'})"  # noqa: E501
    )
    print(
        f"\n{len(per_notebook)} notebooks, slowest {max(per_notebook.values(), default=0):.1f} s; {total}; "
        f"pytest exit status {done.returncode}"
    )
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
