"""Reference answers of lesson 13 (parameter studies) for :func:`dynopt_lite.course.check`.

Each reference is one solve with the library on the lesson's grid (no Dask needed); the registry of
:mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is first checked.
"""

from __future__ import annotations

from ..api import solve
from ..examples.gait import FORMULATION_OPTIONS, STEP_LENGTH, initial_guess, step_problem
from ..examples.oscillator import isolator_problem
from ..studies.grid import Point
from ..studies.task import multiplier_slope
from . import grid
from .checker import exercise

#: The isolator's rattle-space limit of exercise 13.1, m, and the lesson's grid for it.
ISOLATOR_LIMIT = 0.45
ISOLATOR_NODES = 101


@exercise(
    "13.1",
    "dJ*/d limit of the isolator at displacement_limit = 0.45 m (HS, 101 nodes), N/m: a float",
    "solve at two limits a little either side of 0.45 m and divide the change of J* by the change of "
    "the limit; the multipliers of the displacement group give the same number.",
    rtol=0.05,
)
def _ex_13_1():
    solution = solve(isolator_problem(displacement_limit=ISOLATOR_LIMIT), "hs", ISOLATOR_NODES)
    point = Point(0, "isolator", {"displacement_limit": ISOLATOR_LIMIT}, "hs", "casadi", "ipopt", ISOLATOR_NODES)
    return multiplier_slope(point, solution, "displacement_limit")


@exercise(
    "13.2",
    "the gait's effort per metre walked J*/S at 1.2 m/s (HS, the lesson's grid), N^2 m s: a float",
    "one solve from the example's initial guess with the accelerations as variables; divide J* by the "
    "step length of examples.gait.",
    rtol=1e-3,
)
def _ex_13_2():
    problem = step_problem(speed=1.2)
    solution = solve(
        problem,
        "hs",
        grid(full=81, fast=41),
        initial_guess=initial_guess(problem),
        formulation_options=FORMULATION_OPTIONS["hs"],
    )
    return solution.cost / STEP_LENGTH


EXERCISES = (
    _ex_13_1,
    _ex_13_2,
)
