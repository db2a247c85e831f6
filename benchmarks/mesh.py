"""Work and precision of uniform grids against mesh refinement (benchmarks/README.md, "Mesh refinement").

For each (problem, formulation) it solves with the harness's settings (:func:`dynopt_lite.compare.solve_row`)
on a uniform reference grid, on the uniform grids of ``--uniform`` points, and with ``--mesh-tolerance``
from ``--start`` points (:mod:`dynopt_lite.refine`), and prints one line per solve: the grid's points,
the total time (build and solve; all rounds for a refinement, with the estimates), the cost, its
relative error against the reference, the rounds, and the verdict of the re-simulation. It then names
N_u, the smallest uniform grid within ``--accuracy`` of the reference, and compares the refined
solve with it (points and time).

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/mesh.py                                   # suspension, tr and hs
    PYTHONPATH=. python benchmarks/mesh.py --problem suspension --formulations hs --mesh-tolerance 1e-4
"""

from __future__ import annotations

import argparse
import subprocess
import time
import warnings

from dynopt_lite.compare import solve_row


def _time(row) -> float:
    mesh = row.extras.get("mesh_refinement") if row.extras else None
    if mesh is not None:
        return float(mesh["total_time_s"])
    return float((row.wall_time_s or 0.0) + (row.build_time_s or 0.0))


def _line(label, row, reference_cost) -> str:
    error = abs(row.cost - reference_cost) / abs(reference_cost) if row.cost is not None else float("nan")
    mesh = row.extras.get("mesh_refinement") if row.extras else None
    rounds = "-" if mesh is None else f"{len(mesh['rounds']) - 1} ({mesh['status']})"
    return (
        f"| {label:<22} | {row.nodes:>6} | {_time(row):>8.2f} | {row.cost:.6f} | {100 * error:>9.4f} | "
        f"{rounds:<16} | {row.verified} |"
    )


def run(problem, formulation, reference, uniform, start, tolerance, accuracy, refined_only=False) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        refined, _ = solve_row(problem, formulation, "casadi", start, options={"mesh_tolerance": tolerance})
        ref, _ = solve_row(problem, formulation, "casadi", reference)
        rows = (
            [] if refined_only else [(f"uniform {n}", solve_row(problem, formulation, "casadi", n)[0]) for n in uniform]
        )
    print(f"\n{problem}, {formulation}: reference uniform {reference} points, cost {ref.cost:.6f}")
    print("| solve                  | points | time (s) | cost     | error (%) | rounds           | verified |")
    print("|------------------------|--------|----------|----------|-----------|------------------|----------|")
    print(_line(f"uniform {reference}", ref, ref.cost))
    for label, row in rows:
        print(_line(label, row, ref.cost))
    print(_line(f"refined {start}, tol {tolerance:g}", refined, ref.cost))
    close = [row for _, row in rows if abs(row.cost - ref.cost) <= accuracy * abs(ref.cost)]
    if close:
        n_u = close[0]
        print(
            f"N_u = {n_u.nodes} (the smallest uniform grid within {100 * accuracy:g} % of the reference, "
            f"{_time(n_u):.2f} s); refined: {refined.nodes} points ({refined.nodes / n_u.nodes:.2f} N_u), "
            f"{_time(refined):.2f} s, within: {abs(refined.cost - ref.cost) <= accuracy * abs(ref.cost)}"
        )
    else:
        print(f"no uniform grid of {uniform} is within {100 * accuracy:g} % of the reference")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="suspension")
    parser.add_argument("--formulations", default="tr,hs")
    parser.add_argument("--reference", type=int, default=3201)
    parser.add_argument("--uniform", default="101,201,401,801,1601")
    parser.add_argument("--start", type=int, default=51)
    parser.add_argument("--mesh-tolerance", type=float, default=1e-4)
    parser.add_argument("--refined-only", action="store_true", help="leave out the uniform grids but the reference")
    parser.add_argument("--accuracy", type=float, default=2e-4, help="relative cost accuracy (0.02 %%)")
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(f"Measured at commit {commit} ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})")
    uniform = [int(n) for n in args.uniform.split(",")]
    for formulation in args.formulations.split(","):
        run(
            args.problem,
            formulation,
            args.reference,
            uniform,
            args.start,
            args.mesh_tolerance,
            args.accuracy,
            args.refined_only,
        )


if __name__ == "__main__":
    main()
