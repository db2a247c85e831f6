"""Benchmark of the library's sparse SQP (``solver="sqp"``) against IPOPT in the same run.

Rows: the suspension (every simultaneous formulation at N = 200, 400, 800, 1600 intervals by default)
and the arm (hs) and gait (hs, tr) at their default grids, each solved as the command line does
(:func:`dynopt_lite.compare.solve_row`) by IPOPT and by the SQP. Columns: status, iterations, solve
time (``stats["wall_time_s"]``), time per iteration, cost and its relative difference to IPOPT's; for
the SQP also the profile of where an iteration's time goes, summed over its iteration history
(:attr:`Solution.history`: the solver's record, the objective in the problem's units): derivative
evaluation (f, g, gradient, Jacobian; the Hessian is evaluated inside the regularization),
regularization (Hessian and inertia checks by LDL'), the working-set step (KKT solves by LDL',
including the polish of the QP solver's points), QP and line search (without the QP or working-set
step of a second-order correction, which count as theirs); and how many steps came from the
working-set step alone (no QP solver call).

Every solve runs in a fresh subprocess (``--worker``, :func:`common.run_worker`) with one BLAS thread
and a timeout (``--budget`` seconds), so a stuck or crashed solve costs only its row.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/sqp.py                       # the full table
    PYTHONPATH=. python benchmarks/sqp.py --nodes 201 --formulations tr,cd --no-humans
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import common

FORMULATIONS = ("tr", "hs", "cd", "newmark", "hermite", "spline")
PARTS = ("derivatives", "regularization", "working_set", "qp", "line_search")


def worker(example: str, formulation: str, nodes: int | None, solver: str) -> dict:
    """One solve as the command line runs it; the SQP's profile from its iteration history."""
    problem = common.suspension_or_name(example)
    row, solution = common.solve(problem, formulation, "casadi", nodes, solver, verify=False)
    if solution is None:
        return {"status": row.get("status", "error"), "message": str(row.get("message", ""))[:200]}
    record = common.solve_record(solution)
    out = {key: record[key] for key in ("status", "iterations", "nodes", "solve_s", "build_s", "cost")}
    history = solution.history
    if history:
        out["profile"] = {part: sum(entry.get(f"time_{part}_s", 0.0) for entry in history) for part in PARTS}
        out["qp_solves"] = sum(entry.get("qp_solves", 0) for entry in history)
        out["active_set_changes"] = sum(entry.get("active_set_changes", 0) for entry in history)
        out["working_set_steps"] = sum(bool(entry.get("working_set_step")) for entry in history)
    return out


def run_one(example, formulation, nodes, solver, budget) -> dict:
    result = common.run_worker(__file__, [example, formulation, str(nodes or 0), solver], budget, retries=1)
    if result["status"] == "timeout":
        return {"status": f"timeout ({budget:.0f} s)"}
    if result["status"] == "error" and "returncode" in result:
        return {"status": f"crashed (exit {result['returncode']})", "message": result["error"][-200:]}
    return result


def table(rows) -> str:
    head = (
        "| example | formulation | nodes | solver | status | iterations | working-set steps | solve s | "
        "s / iteration | cost | vs IPOPT | derivatives | regularization | working set | QP | line search |"
    )
    lines = [head, "|" + "|".join("---" for _ in range(16)) + "|"]
    for r in rows:
        it = r.get("iterations")
        per = r["solve_s"] / it if it else None
        prof = r.get("profile")
        shares = ["" for _ in PARTS]
        if prof and sum(prof.values()) > 0:  # the SQP's rows only
            total = sum(prof.values())
            shares = [f"{100 * prof[part] / total:.0f} %" for part in PARTS]
        fmt = lambda v, spec: "" if v is None else format(v, spec)
        lines.append(
            "| "
            + " | ".join(
                [
                    r["example"],
                    r["formulation"],
                    str(r.get("nodes", "")),
                    r["solver"],
                    str(r["status"]),
                    fmt(it, "d"),
                    fmt(r.get("working_set_steps") if r["solver"] == "sqp" else None, "d"),
                    fmt(r.get("solve_s"), ".2f"),
                    fmt(per, ".3f"),
                    fmt(r.get("cost"), ".6g"),
                    fmt(r.get("vs_ipopt"), "+.2e"),
                    *shares,
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", nargs=4, metavar=("EXAMPLE", "FORMULATION", "NODES", "SOLVER"))
    parser.add_argument("--nodes", default="201,401,801,1601", help="suspension grid points, comma-separated")
    parser.add_argument("--formulations", default=",".join(FORMULATIONS))
    parser.add_argument("--no-humans", action="store_true", help="leave out the arm and the gait")
    parser.add_argument("--budget", type=float, default=900.0, help="seconds per solve")
    parser.add_argument("--json", default=None, help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    if args.worker:
        example, formulation, nodes, solver = args.worker
        common.worker_result(worker(example, formulation, int(nodes) or None, solver))
        return
    print(common.stamp(), file=sys.stderr, flush=True)
    cases = [("suspension", f, int(n)) for n in args.nodes.split(",") if n for f in args.formulations.split(",")]
    if not args.no_humans:
        cases += [("arm", "hs", None), ("gait", "hs", None), ("gait", "tr", None)]
    rows = []
    for example, formulation, nodes in cases:
        pair = {}
        for solver in ("ipopt", "sqp"):
            result = run_one(example, formulation, nodes, solver, args.budget)
            result.update(example=example, formulation=formulation, solver=solver)
            result.setdefault("nodes", nodes)
            pair[solver] = result
            rows.append(result)
        if pair["ipopt"].get("cost") and pair["sqp"].get("cost") is not None:
            pair["sqp"]["vs_ipopt"] = pair["sqp"]["cost"] / pair["ipopt"]["cost"] - 1
        print(
            f"{example} {formulation} {nodes}: "
            + ", ".join(
                f"{s} {pair[s]['status']} {pair[s].get('iterations')} it {pair[s].get('solve_s', 0):.1f} s"
                for s in pair
            ),
            file=sys.stderr,
            flush=True,
        )
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
