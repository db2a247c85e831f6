"""Time every lesson and solution notebook as CI runs them (nbval, ``DYNOPT_LITE_FAST=1``).

Prints one row per notebook (seconds of its cells, kernel start-up included, from pytest's JUnit XML)
and the total wall time, against the course's budgets: each notebook under 45 s, the whole set under
8 minutes on 2 cores. A measurement, not a test: nothing here fails on a slow machine.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/lessons.py
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_BUDGET_S = 45.0
TOTAL_BUDGET_S = 8 * 60.0


def main() -> int:
    env = {**os.environ, "CI": "true", "DYNOPT_LITE_FAST": "1", "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "lessons.xml"
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbval-lax",
                               "lessons", f"--junitxml={report}"], cwd=ROOT, env=env)
        wall = time.perf_counter() - start
        per_notebook = defaultdict(float)
        cells = defaultdict(int)
        for case in ET.parse(report).getroot().iter("testcase"):
            name = case.get("classname") or case.get("file") or "?"
            per_notebook[name] += float(case.get("time", 0.0))
            cells[name] += 1
    width = max(map(len, per_notebook), default=10)
    print(f"\n{'notebook':{width}s}  cells  seconds  within {NOTEBOOK_BUDGET_S:.0f} s")
    for name in sorted(per_notebook):
        seconds = per_notebook[name]
        print(f"{name:{width}s}  {cells[name]:5d}  {seconds:7.1f}  {'yes' if seconds < NOTEBOOK_BUDGET_S else 'NO'}")
    print(f"\n{len(per_notebook)} notebooks, slowest {max(per_notebook.values(), default=0):.1f} s; "
          f"whole set {wall:.0f} s wall (budget {TOTAL_BUDGET_S:.0f} s: "
          f"{'within' if wall < TOTAL_BUDGET_S else 'OVER'}); pytest exit status {done.returncode}")
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
