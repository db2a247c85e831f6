"""The verdict of ``Solution.verify()`` on coarse and sound grids (benchmarks/README.md, "Verdict").

For each case (problem, formulation, number of grid points) it solves with the harness's settings
(:func:`dynopt_lite.compare.solve_row`, or ``dl.solve`` with the cart-pole's guess), re-simulates with
``verify()`` and prints one line: the verdict, the re-simulation window (s; inf for one replay), the
largest growth rate (1/s), the worst miss of each kind in per cent of its scale, and the reason.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/verdict.py            # every case
    PYTHONPATH=. python benchmarks/verdict.py cartpole   # the cases of one problem
"""

from __future__ import annotations

import sys
import warnings

import common

import dynopt_lite as dl
from dynopt_lite.compare import SOLVER_OPTIONS
from dynopt_lite.examples.cartpole import swing_up_guess, swing_up_problem

CASES = [
    ("isolator", "tr", 4),
    ("isolator", "tr", 101),
    ("isolator", "hs", 101),
    ("suspension", "cd", 101),
    ("suspension", "spline", 101),
    ("suspension", "cd", 401),
    ("suspension", "hs", 401),
    ("cartpole", "hs", 6),
    ("cartpole", "hs", 51),
    ("cartpole", "tr", 26),
    ("cartpole", "tr", 51),
    ("cartpole", "cd", 21),
    ("cartpole", "cd", 41),
    ("arm", "tr", 11),
    ("arm", "hs", 11),
    ("arm", "tr", 21),
    ("arm", "cd", 21),
    ("gait", "hs", 21),
    ("gait", "tr", 21),
    ("gait", "tr", 81),
]


def solve_case(problem: str, formulation: str, nodes: int):
    """The Solution of one case."""
    if problem == "cartpole":
        cartpole = swing_up_problem()
        options = {"accelerations": "variables"} if formulation in ("tr", "hs") else None
        return dl.solve(
            cartpole,
            formulation,
            nodes=nodes,
            initial_guess=swing_up_guess(cartpole),
            formulation_options=options,
            **SOLVER_OPTIONS["ipopt"],
        )
    return common.solve(problem, formulation, nodes=nodes, verify=False)[1]


def main(argv: list[str]) -> None:
    wanted = set(argv)
    print(common.stamp())
    print("problem     formulation nodes verified window_s  rate_1/s  limit%  boundary%  defect%  cost%  reason")
    for problem, formulation, nodes in CASES:
        if wanted and problem not in wanted:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = solve_case(problem, formulation, nodes)
            check = solution.verify()

        def worst(kind, misses=check.misses):
            values = [m.fraction for m in misses.values() if m.kind == kind]
            return f"{100 * max(values):.3g}" if values else "-"

        rate = "-" if check.growth_rate is None else f"{check.growth_rate:.3g}"
        print(
            f"{problem:<11} {formulation:<11} {nodes:>5} {check.verified!s:<8} {check.window:<9.3g} {rate:<9} "
            f"{worst('limit'):<7} {worst('boundary'):<10} {worst('defect'):<8} {worst('cost'):<6} {check.reason}",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
