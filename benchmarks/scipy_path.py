"""The SciPy path (trust-constr) against IPOPT, in the same run, with the profile of a trust-constr iteration.

Rows: the suspension (every simultaneous formulation, N = 200 and more intervals) and the arm and gait
examples at their default grids (hs, the command line's initial guesses and formulation options, through
:func:`dynopt_lite.compare.solve_row`, exactly as ``dynopt-lite solve NAME --formulation F --backend B``
runs them). For each configuration IPOPT runs first, then trust-constr; a row gives iterations, the
solver call's wall time (``stats["wall_time_s"]``), time per iteration, the cost, and for trust-constr
its cost relative to IPOPT's and its time as a multiple of IPOPT's.

Every trust-constr solve is profiled: the time spent in the derivative engine (the methods of
:class:`dynopt_lite.nlp.NumericNLP`: values, gradient, Jacobian, Lagrangian Hessian), in the
factorizations of the augmented system and in the solves with it
(:mod:`dynopt_lite.solvers.augmented_system`; the solves include the pivoted factorizations made for
solves whose refinement stalled, counted in ``pivoted``), and the rest (SciPy's own Python: the
barrier bookkeeping, projected CG, the trust-region logic, assembling its matrices). The times and counts
are the solver interface's record of the run (``stats["timings"]``, ``stats["solver_stats"]``).

Usage (from the repository root; one BLAS thread is set below)::

    PYTHONPATH=. python benchmarks/scipy_path.py                       # suspension N = 200, arm, gait
    PYTHONPATH=. python benchmarks/scipy_path.py --intervals 200,400,800,1600 --examples none
    PYTHONPATH=. python benchmarks/scipy_path.py --formulations tr --intervals 200 --examples arm
    PYTHONPATH=. python benchmarks/scipy_path.py --json benchmarks/scipy_path.json --markdown
"""

from __future__ import annotations

import os

import common

for _name, _value in common.ONE_BLAS_THREAD.items():  # before NumPy loads its BLAS
    os.environ.setdefault(_name, _value)

import argparse  # noqa: E402
import json  # noqa: E402

SIMULTANEOUS = ("tr", "hs", "cd", "newmark", "hermite", "spline")
EXAMPLES = {"arm": "hs", "gait": "hs"}
DERIVATIVE_METHODS = ("cost", "constraints", "cost_gradient", "constraint_jacobian", "lagrangian_hessian")


def measure(problem: str, formulation: str, nodes: int | None, budget: float) -> list[dict]:
    """IPOPT then trust-constr on one configuration; two rows."""
    rows = []
    for backend in ("casadi", "scipy"):
        options = {"max_wall_time": budget} if backend == "scipy" else {}
        row, solution = common.solve(problem, formulation, backend, nodes, None, options=options, verify=False)
        record = {
            "problem": problem,
            "formulation": formulation,
            "backend": backend,
            "solver": row.get("solver"),
            "status": row.get("status"),
            "success": bool(row.get("success")),
            "nodes": row.get("nodes"),
        }
        if solution is not None:
            stats = solution.stats
            solved = common.solve_record(solution)
            iterations, seconds = solved["iterations"], solved["solve_s"]
            record.update({key: solved[key] for key in ("iterations", "solve_s", "build_s")})
            record["ms_per_iteration"] = 1e3 * seconds / max(iterations, 1)
            record.update({key: solved[key] for key in ("cost", "n_variables")})
            if backend == "scipy":
                timings, counts = stats.get("timings", {}), stats.get("solver_stats", {})
                record["profile_s"] = {
                    "derivatives": sum(timings.get(f"{name}_s", 0.0) for name in DERIVATIVE_METHODS),
                    "factorization": timings.get("factorization_s", 0.0),
                    "augmented solves": timings.get("augmented_solves_s", 0.0),
                }
                record["profile_calls"] = {
                    "derivatives": sum(counts.get(f"{name}_calls", 0) for name in DERIVATIVE_METHODS),
                    "factorization": counts.get("factorizations", 0),
                    "augmented solves": counts.get("augmented_solves_calls", 0),
                }
                record["profile_s"]["rest (SciPy)"] = seconds - sum(record["profile_s"].values())
                record["pivoted"] = {key: counts.get(key, 0) for key in ("pivoted_factorizations", "pivoted_solves")}
                record["factorizations"] = counts.get("factorizations", 0)
        rows.append(record)
    ipopt, trust = rows
    if "cost" in ipopt and "cost" in trust:
        trust["cost_vs_ipopt"] = trust["cost"] / ipopt["cost"] - 1
        trust["time_vs_ipopt"] = trust["solve_s"] / ipopt["solve_s"]
    return rows


def _cell(row, key, fmt):
    return format(row[key], fmt) if key in row else "-"


def table(rows) -> str:
    head = (
        "| problem | formulation | points | solver | status | iter | solve s | ms/iter | cost | "
        "cost vs IPOPT | time vs IPOPT |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        versus = (
            f"{_cell(r, 'cost_vs_ipopt', '+.1e')} | {_cell(r, 'time_vs_ipopt', '.1f')}x"
            if r["backend"] == "scipy"
            else " | "
        )
        lines.append(
            f"| {r['problem']} | {r['formulation']} | {r['nodes']} | {r['solver']} | {r['status']} | "
            f"{_cell(r, 'iterations', 'd')} | {_cell(r, 'solve_s', '.2f')} | "
            f"{_cell(r, 'ms_per_iteration', '.1f')} | {_cell(r, 'cost', '.7g')} | {versus} |"
        )
    return "\n".join(lines)


def profile_table(rows) -> str:
    labels = ("derivatives", "factorization", "augmented solves", "rest (SciPy)")
    head = (
        "| problem | formulation | points | iter | "
        + " | ".join(f"{label} ms/iter (%)" for label in labels)
        + " | factorizations (pivoted) |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        if r["backend"] != "scipy" or "profile_s" not in r:
            continue
        per = r["iterations"] or 1
        cells = " | ".join(
            f"{1e3 * r['profile_s'][label] / per:.1f} ({r['profile_s'][label] / r['solve_s']:.0%})" for label in labels
        )
        pivoted = r.get("pivoted", {}).get("pivoted_factorizations", 0)
        lines.append(
            f"| {r['problem']} | {r['formulation']} | {r['nodes']} | {r['iterations']} | {cells} | "
            f"{r.get('factorizations', '-')} ({pivoted}) |"
        )
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", default="200", help="suspension grids, N intervals (comma-separated)")
    parser.add_argument("--formulations", default=",".join(SIMULTANEOUS))
    parser.add_argument("--examples", default="arm,gait", help="arm, gait, both or none (hs, default grid)")
    parser.add_argument("--budget", type=float, default=600.0, help="trust-constr max_wall_time per solve, s")
    parser.add_argument("--json", help="write the rows to this file")
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown only")
    args = parser.parse_args(argv)
    print(common.stamp(), flush=True)
    print(f"# {common.versions()}", flush=True)
    configurations = [
        ("suspension", f, int(n) + 1) for n in args.intervals.split(",") if n for f in args.formulations.split(",") if f
    ]
    examples = [] if args.examples == "none" else [e for e in args.examples.split(",") if e]
    configurations += [(name, EXAMPLES[name], None) for name in examples]
    rows = []
    for problem, formulation, nodes in configurations:
        pair = measure(problem, formulation, nodes, args.budget)
        rows += pair
        if not args.markdown:
            for r in pair:
                print(json.dumps({k: v for k, v in r.items() if k != "profile_calls"}), flush=True)
    print(f"# load average at end {os.getloadavg()}")
    print(table(rows))
    print()
    print(profile_table(rows))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1)


if __name__ == "__main__":
    main()
