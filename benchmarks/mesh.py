"""Work and precision of uniform grids against mesh refinement (benchmarks/README.md, "Mesh refinement").

For each (problem, formulation) it solves with the harness's settings (:func:`dynopt_lite.compare.solve_row`)
on a uniform reference grid, on the uniform grids of ``--uniform`` points, and with each of
``--mesh-tolerances`` from ``--start`` points (:mod:`dynopt_lite.refine`), and prints a Markdown table
with one line per solve: the grid's points, the total time (build and solve; all rounds for a
refinement), the cost, its relative error against the reference, the rounds, the re-simulated peak's
excess over the cost (a peak cost only), the worst re-simulated violation (per cent of its limit) and the verdict. A
second table lists every refinement's rounds: nodes, largest estimate, the round's cost error against
the reference and its time. It then names N_u, the smallest uniform grid within ``--accuracy`` of the
reference, and compares each refined solve with it (points and time).

``--start default`` starts from the example's default grid, and ``--reference 4x`` takes the uniform
grid of four times the default intervals as the reference (the arm and the gait).

``--plot FILE`` draws the work-precision diagram of the run (cost error against points and against
total time, log-log; uniform grids as a line, each refinement as a star) into a PNG file.

Usage (from the repository root; the machine's load goes into the stamp)::

    PYTHONPATH=. nice python benchmarks/mesh.py                                  # suspension, tr and hs
    PYTHONPATH=. nice python benchmarks/mesh.py --mesh-tolerances 1e-4,1e-5 \\
        --plot benchmarks/figures/mesh_suspension.png
    PYTHONPATH=. nice python benchmarks/mesh.py --formulations cd,newmark --reference 1601 --uniform 101,201,401,801
    PYTHONPATH=. nice python benchmarks/mesh.py --problem arm --formulations hs --start default \\
        --reference 4x --uniform ""
"""

from __future__ import annotations

import argparse
import re
import warnings

import common

from dynopt_lite.compare import default_nodes


def _time(row) -> float:
    mesh = row.extras.get("mesh_refinement") if row.extras else None
    if mesh is not None:
        return float(mesh["total_time_s"])
    return float((row.wall_time_s or 0.0) + (row.build_time_s or 0.0))


def _error(cost, reference_cost) -> float:
    return abs(cost - reference_cost) / abs(reference_cost) if cost is not None else float("nan")


def _violation(row) -> str:
    found = re.search(r"by ([0-9.eE+-]+) % of its limit", row.verification_reason or "")
    return found.group(1) if found else "0"


def _peak_excess(row) -> str:
    if not row.extras.get("peak_cost"):
        return "-"
    verification = row.verification or {}
    peaks = [v for k, v in verification.items() if k != "max_violation" and isinstance(v, (int, float))]
    if not peaks or row.cost is None:
        return "-"
    return f"{100 * (peaks[0] - row.cost) / abs(row.cost):.4f}"


def _line(label, row, reference_cost) -> str:
    mesh = row.extras.get("mesh_refinement") if row.extras else None
    rounds = "-" if mesh is None else f"{len(mesh['rounds']) - 1} ({mesh['status']})"
    cost = f"{row.cost:.6f}" if row.cost is not None else "-"
    return (
        f"| {label:<24} | {row.nodes:>6} | {_time(row):>8.2f} | {cost} "
        f"| {100 * _error(row.cost, reference_cost):>9.4f} "
        f"| {rounds:<15} | {_peak_excess(row):>9} | {_violation(row):>9} | {row.verified} |"
    )


def _solve(problem, formulation, nodes, options=None):
    """The harness's row, marked with whether the problem's cost is a peak (the "peak" column)."""
    row, solution = common.solve(problem, formulation, "casadi", nodes, options=options)
    cost = solution.problem.cost if solution is not None else None
    row.extras["peak_cost"] = cost is not None and cost.peak is not None
    return row


def run(problem, formulation, reference, uniform, start, tolerances, accuracy) -> dict:
    """Solve, print the tables of one formulation, and return its work-precision points:
    ``{"uniform": [(points, time, error)], "refined": [(points, time, error, tolerance)]}``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ref = _solve(problem, formulation, reference)
        rows = [(f"uniform {n}", _solve(problem, formulation, n)) for n in uniform]
        refined = [(tol, _solve(problem, formulation, start, {"mesh_tolerance": tol})) for tol in tolerances]
    print(f"\n{problem}, {formulation}: reference uniform {reference} points, cost {ref.cost:.6f}\n")
    print(
        "| solve                    | points | time (s) | cost     | error (%) | rounds          "
        "| peak (%)  | viol. (%) | verified |"
    )
    print(
        "|--------------------------|--------|----------|----------|-----------|-----------------"
        "|-----------|-----------|----------|"
    )
    print(_line(f"uniform {reference}", ref, ref.cost))
    for label, row in rows:
        print(_line(label, row, ref.cost))
    for tol, row in refined:
        print(_line(f"refined {start}, tol {tol:g}", row, ref.cost))
    print("\nRounds:\n")
    print("| tolerance | round | nodes | max estimate | cost error (%) | time (s) | success |")
    print("|-----------|-------|-------|--------------|----------------|----------|---------|")
    for tol, row in refined:
        mesh = (row.extras or {}).get("mesh_refinement") or {"rounds": []}
        for k, r in enumerate(mesh["rounds"]):
            error = 100 * _error(r["cost"], ref.cost) if r["cost"] is not None else float("nan")
            estimate = r["max_estimate"] if r["max_estimate"] is not None else float("nan")
            print(
                f"| {tol:<9g} | {k:>5} | {r['nodes']:>5} | {estimate:>12.3g} | {error:>14.4f} "
                f"| {r['time_s']:>8.2f} | {r['success']} |"
            )
    points = {
        "uniform": [(row.nodes, _time(row), _error(row.cost, ref.cost)) for _, row in rows],
        "refined": [(row.nodes, _time(row), _error(row.cost, ref.cost), tol) for tol, row in refined],
    }
    close = [row for _, row in rows if _error(row.cost, ref.cost) <= accuracy]
    if not close:
        print(f"\nno uniform grid of {uniform} is within {100 * accuracy:g} % of the reference")
        return points
    n_u = close[0]
    print(
        f"\nN_u = {n_u.nodes} (the smallest uniform grid within {100 * accuracy:g} % of the reference, "
        f"{_time(n_u):.2f} s)"
    )
    for tol, row in refined:
        print(
            f"- tol {tol:g}: {row.nodes} points ({row.nodes / n_u.nodes:.2f} N_u), {_time(row):.2f} s "
            f"({_time(row) / _time(n_u):.2f} of N_u's), within: {_error(row.cost, ref.cost) <= accuracy}"
        )
    return points


def plot(study: dict, problem: str, accuracy: float, path: str) -> None:
    """The work-precision diagram of ``study`` (formulation -> the points :func:`run` returns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for k, (formulation, points) in enumerate(study.items()):
        color = f"C{k}"
        for axis, column in zip(axes, (0, 1)):
            uniform = [p for p in points["uniform"] if p[2] > 0]
            axis.loglog(
                [p[column] for p in uniform], [p[2] for p in uniform], "o-", color=color, label=f"{formulation} uniform"
            )
            refined = [p for p in points["refined"] if p[2] > 0]
            axis.loglog(
                [p[column] for p in refined],
                [p[2] for p in refined],
                "*",
                color=color,
                markersize=12,
                label=f"{formulation} refined (" + ", ".join(f"{p[3]:g}" for p in refined) + ")",
            )
    for axis, label in zip(axes, ("grid points", "total time, all rounds (s)")):
        axis.axhline(accuracy, color="0.5", linestyle="--", linewidth=1)
        axis.set_xlabel(label)
        axis.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("|J - J_ref| / J_ref")
    axes[0].legend(fontsize=8)
    figure.suptitle(f"{problem}: work and precision, uniform grids against mesh refinement (dashed: {accuracy:g})")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    print(f"\nwork-precision diagram: {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="suspension")
    parser.add_argument("--formulations", default="tr,hs")
    parser.add_argument("--reference", default="3201", help="points of the reference grid, or 4x (the default grid's)")
    parser.add_argument("--uniform", default="101,201,401,801,1601")
    parser.add_argument("--start", default="51", help="points of the starting grid, or default (the example's)")
    parser.add_argument("--mesh-tolerances", default="1e-4", help="comma-separated tolerances")
    parser.add_argument("--accuracy", type=float, default=2e-4, help="relative cost accuracy (0.02 %%)")
    parser.add_argument("--plot", help="write the work-precision diagram to this PNG file")
    args = parser.parse_args()
    print(common.stamp())
    defaults = default_nodes(args.problem)
    start = defaults if args.start == "default" else int(args.start)
    reference = 4 * (defaults - 1) + 1 if args.reference == "4x" else int(args.reference)
    uniform = [int(n) for n in args.uniform.split(",") if n]
    tolerances = [float(t) for t in args.mesh_tolerances.split(",")]
    study = {}
    for formulation in args.formulations.split(","):
        study[formulation] = run(args.problem, formulation, reference, uniform, start, tolerances, args.accuracy)
    if args.plot:
        plot(study, args.problem, args.accuracy, args.plot)


if __name__ == "__main__":
    main()
