"""The acceptance commands of the sparse-SQP and SciPy-path targets, run exactly as a user types them.

Each row is one ``dynopt-lite solve ... --json`` command run in a subprocess (one BLAS thread, a
timeout), paired with the reference command it is judged against (IPOPT for the SQP, CasADi for the
SciPy path) run right before it in the same process tree, so that both see the same machine load.
Columns: both commands' status and cost, the relative cost difference, the solve times
(``wall_time_s`` of the JSON: the solver's wall time) and the command times (the whole process:
start-up, build, solve, verification), and the verdict of each target:

* ``solve suspension --formulation F --solver sqp`` for the six simultaneous formulations: success,
  cost within 0.1 % of ``--solver ipopt``; the six together at most 10x IPOPT's six (solve times);
* ``solve arm --formulation hs --solver sqp`` (2 %) and ``solve gait --formulation hs|tr --solver sqp``
  (1 %) against IPOPT;
* ``solve suspension --formulation tr --backend scipy --nodes 201``: success, 0.1 %, at most 10x
  CasADi's command time;
* ``solve arm|gait --formulation hs --backend scipy``: success, 1 %, the command under 120 s.

``--out FILE`` keeps the rows (every cost at full precision) as JSON; ``--against FILE`` compares
this run's costs with such a file, command by command (the relative difference of each command's
cost and of its reference's, and whether both agree to :data:`SAME_COST`): the check that a change
meant to leave results alone did so, for example two checkouts of the library run by putting each
one's ``dynopt-lite`` first on the PATH.

Usage (from the repository root; the ``dynopt-lite`` command of the active environment)::

    python benchmarks/acceptance.py            # every target
    python benchmarks/acceptance.py --only sqp # or: scipy
    python benchmarks/acceptance.py --out before.json
    python benchmarks/acceptance.py --against before.json
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time

import common

FORMULATIONS = ("tr", "hs", "cd", "newmark", "hermite", "spline")

#: Relative cost difference below which two runs of one command count as the same result.
SAME_COST = 1e-8


def run(arguments: list[str], budget: float) -> dict:
    """One ``dynopt-lite`` command with ``--json``; its JSON plus the command's wall time."""
    command = [shutil.which("dynopt-lite") or "dynopt-lite", *arguments, "--json"]
    start = time.perf_counter()
    # the active environment's dynopt-lite, as typed: PYTHONPATH is left as it is
    done = common.run_command(command, budget, env=common.subprocess_env(pythonpath=False), cwd=None)
    if done is None:
        return {"status": f"timeout ({budget:.0f} s)", "success": False, "command_s": budget}
    elapsed = time.perf_counter() - start
    try:
        row = json.loads(done.stdout)
    except json.JSONDecodeError:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or [""]
        return {"status": f"exit {done.returncode}: {tail[0][:80]}", "success": False, "command_s": elapsed}
    row["command_s"] = elapsed
    return row


def pair(arguments: list[str], reference: list[str], tolerance: float, budget: float) -> dict:
    """The reference command, then the command under test; their comparison."""
    ref, out = run(reference, budget), run(arguments, budget)
    cost_ok = bool(out.get("success")) and bool(ref.get("success"))
    relative = relative_difference(out.get("cost"), ref.get("cost"))
    if relative is not None:
        cost_ok = cost_ok and abs(relative) <= tolerance
    return {
        "command": " ".join(["dynopt-lite", *arguments]),
        "ref": ref,
        "out": out,
        "relative": relative,
        "cost_ok": cost_ok,
        "tolerance": tolerance,
    }


def _fmt(value, spec=".3g"):
    return common.fmt(value, spec, missing="")


def table(rows: list[dict]) -> str:
    lines = [
        "| command | status | reference status | cost | reference cost | rel. difference | within | solve s | "
        "reference solve s | command s | reference command s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out, ref = r["out"], r["ref"]
        lines.append(
            f"| `{r['command']}` | {out.get('status')} | {ref.get('status')} | {_fmt(out.get('cost'), '.6g')} | "
            f"{_fmt(ref.get('cost'), '.6g')} | {_fmt(r['relative'], '+.2e')} | "
            f"{'yes' if r['cost_ok'] else 'NO'} ({r['tolerance']:.1%}) | {_fmt(out.get('wall_time_s'), '.2f')} | "
            f"{_fmt(ref.get('wall_time_s'), '.2f')} | {_fmt(out.get('command_s'), '.1f')} | "
            f"{_fmt(ref.get('command_s'), '.1f')} |"
        )
    return "\n".join(lines)


def sqp_targets(budget: float) -> tuple[list[dict], list[str]]:
    rows, verdicts = [], []
    for f in FORMULATIONS:
        base = ["solve", "suspension", "--formulation", f]
        rows.append(pair([*base, "--solver", "sqp"], [*base, "--solver", "ipopt"], 1e-3, budget))
    six = rows[:]
    sqp_time = sum(r["out"].get("wall_time_s") or r["out"]["command_s"] for r in six)
    ipopt_time = sum(r["ref"].get("wall_time_s") or r["ref"]["command_s"] for r in six)
    ratio = sqp_time / ipopt_time
    all_ok = all(r["cost_ok"] for r in six)
    verdicts.append(
        f"suspension, six formulations with --solver sqp: {'all' if all_ok else 'NOT all'} successful within 0.1 % "
        f"of IPOPT; solve time {sqp_time:.1f} s against IPOPT's {ipopt_time:.1f} s = {ratio:.2f}x "
        f"(target at most 10x) -> {'MET' if all_ok and ratio <= 10 else 'NOT MET'}"
    )
    for example, formulation, tolerance in (("arm", "hs", 0.02), ("gait", "hs", 0.01), ("gait", "tr", 0.01)):
        base = ["solve", example, "--formulation", formulation]
        r = pair([*base, "--solver", "sqp"], [*base, "--solver", "ipopt"], tolerance, budget)
        rows.append(r)
        verdicts.append(
            f"{example} {formulation} --solver sqp: {r['out'].get('status')}, {_fmt(r['relative'], '+.2e')} "
            f"against IPOPT (target {tolerance:.0%}) -> {'MET' if r['cost_ok'] else 'NOT MET'}"
        )
    return rows, verdicts


def scipy_targets(budget: float) -> tuple[list[dict], list[str]]:
    rows, verdicts = [], []
    base = ["solve", "suspension", "--formulation", "tr", "--nodes", "201"]
    r = pair([*base, "--backend", "scipy"], [*base, "--backend", "casadi"], 1e-3, budget)
    rows.append(r)
    ratio = r["out"]["command_s"] / r["ref"]["command_s"]
    solve_ratio = None
    if r["out"].get("wall_time_s") and r["ref"].get("wall_time_s"):
        solve_ratio = r["out"]["wall_time_s"] / r["ref"]["wall_time_s"]
    verdicts.append(
        f"suspension tr 201 --backend scipy: {r['out'].get('status')}, {_fmt(r['relative'], '+.2e')}, command time "
        f"{ratio:.2f}x CasADi's, solve time {_fmt(solve_ratio, '.2f')}x (target 0.1 %, at most 10x) -> "
        f"{'MET' if r['cost_ok'] and ratio <= 10 and (solve_ratio or 99) <= 10 else 'NOT MET'}"
    )
    for example in ("arm", "gait"):
        base = ["solve", example, "--formulation", "hs"]
        r = pair([*base, "--backend", "scipy"], [*base, "--backend", "casadi"], 1e-2, budget)
        rows.append(r)
        seconds = r["out"]["command_s"]
        verdicts.append(
            f"{example} hs --backend scipy: {r['out'].get('status')}, {_fmt(r['relative'], '+.2e')}, command "
            f"{seconds:.1f} s (target 1 %, under 120 s) -> {'MET' if r['cost_ok'] and seconds < 120 else 'NOT MET'}"
        )
    return rows, verdicts


def relative_difference(a, b):
    """a / b - 1, or None when either is missing."""
    return None if a is None or b is None else a / b - 1.0


def agreement(rows: list[dict], earlier: list[dict]) -> tuple[str, bool]:
    """The table of each command's cost against an earlier run's (by command), and whether every
    command and reference cost present in both agrees to :data:`SAME_COST`."""
    before = {r["command"]: r for r in earlier}
    lines = [
        "| command | cost | earlier cost | rel. difference | reference rel. difference | same to 1e-8 |",
        "|---|---|---|---|---|---|",
    ]
    every = True
    for r in rows:
        old = before.get(r["command"])
        if old is None:
            lines.append(
                f"| `{r['command']}` | {_fmt(r['out'].get('cost'), '.12g')} | (not in the earlier run) | | | |"
            )
            continue
        ours = relative_difference(r["out"].get("cost"), old["out"].get("cost"))
        reference = relative_difference(r["ref"].get("cost"), old["ref"].get("cost"))
        same = ours is not None and reference is not None and max(abs(ours), abs(reference)) <= SAME_COST
        every = every and same
        lines.append(
            f"| `{r['command']}` | {_fmt(r['out'].get('cost'), '.12g')} | {_fmt(old['out'].get('cost'), '.12g')} | "
            f"{_fmt(ours, '+.2e')} | {_fmt(reference, '+.2e')} | {'yes' if same else 'NO'} |"
        )
    return "\n".join(lines), every


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("sqp", "scipy"), help="run one group of targets")
    parser.add_argument("--budget", type=float, default=900.0, help="timeout of one command, s")
    parser.add_argument("--out", help="write the rows as JSON to this file")
    parser.add_argument("--against", help="compare the costs with the rows of an earlier --out file")
    args = parser.parse_args(argv)
    print(common.stamp(), flush=True)
    print()
    rows, verdicts = [], []
    for name, targets in (("sqp", sqp_targets), ("scipy", scipy_targets)):
        if args.only in (None, name):
            r, v = targets(args.budget)
            rows += r
            verdicts += v
    print(table(rows))
    print()
    for line in verdicts:
        print(f"* {line}")
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(rows, handle, indent=1)
    if args.against:
        with open(args.against) as handle:
            text, every = agreement(rows, json.load(handle))
        print(f"\ncosts against {args.against}:\n")
        print(text)
        print(f"\n* every cost the same to {SAME_COST:g}: {'yes' if every else 'NO'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
