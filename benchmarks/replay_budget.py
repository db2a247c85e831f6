"""Right-hand-side evaluations of the examples' re-simulations, against the budget
:data:`dynopt_lite.simulation.REPLAY_BUDGET` (benchmarks/README.md, "Re-simulation budget").

For each example at its harness grid it solves (CasADi/IPOPT), re-simulates with ``verify()`` (its
automatic windows and one open-loop replay over [0, T]) and, for the arm, with
:func:`~dynopt_lite.examples.arm.resimulate_windows` (0.1 s windows), and prints the most
right-hand-side evaluations one integration used, its share of the budget and the wall time.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/replay_budget.py
"""

from __future__ import annotations

import math
import time
import warnings

import common

import dynopt_lite as dl
from dynopt_lite.examples.arm import lifting_problem, resimulate_windows
from dynopt_lite.examples.gait import step_problem
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.examples.suspension import DEFAULT_NODES, suspension_problem
from dynopt_lite.simulation import REPLAY_BUDGET

CASES = [
    ("isolator", isolator_problem, "hs", 101),
    ("suspension", suspension_problem, "tr", DEFAULT_NODES),
    ("arm", lifting_problem, "tr", 21),
    ("gait", step_problem, "hs", 81),
]


def timed(replay):
    """(evaluations, seconds) of one re-simulation ``replay() -> evaluations``."""
    start = time.perf_counter()
    evaluations = replay()
    return evaluations, time.perf_counter() - start


def main() -> None:
    print(common.stamp())
    print(f"budget {REPLAY_BUDGET} evaluations per integration\n")
    print(f"{'example':>10} {'formulation':>11} {'nodes':>5} {'replay':>22} {'evaluations':>11} {'budget':>7} {'s':>6}")
    for name, make, formulation, nodes in CASES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = dl.solve(make(), formulation, nodes)
        replays = {
            "verify() windows": lambda s=solution: s.verify().trajectory.evaluations,
            "verify() over [0, T]": lambda s=solution: s.verify(window=math.inf).trajectory.evaluations,
        }
        if name == "arm":
            replays["0.1 s windows"] = lambda s=solution: resimulate_windows(s, windows=10)["evaluations"]
        for label, replay in replays.items():
            evaluations, seconds = timed(replay)
            share = evaluations / REPLAY_BUDGET
            case = f"{name:>10} {formulation:>11} {nodes:>5} {label:>22}"
            print(f"{case} {evaluations:>11} {share:>7.1%} {seconds:>6.2f}")


if __name__ == "__main__":
    main()
