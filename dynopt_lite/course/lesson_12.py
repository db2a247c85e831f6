"""Reference answers of lesson 12 (evaluation of the formulations) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

from .. import api
from ..api import transcribe
from ..examples.gait import CLEARANCE_KNEE, initial_guess, step_problem
from ..examples.suspension import DEFAULT_NODES, suspension_problem
from . import grid
from .checker import exercise


@exercise(
    "12.1",
    "(variables, free variables) of HS with accelerations as variables on the walker at twice the lesson's intervals",
    "predicted_sizes of the lesson, with N' = 2N: free = variables - equalities.",
)
def _ex_12_1():
    nodes = 2 * (grid(full=81, fast=41) - 1) + 1
    transcription = transcribe(step_problem(), "hs", nodes, accelerations="variables")
    lower, upper = transcription.constraint_bounds()
    size = transcription.layout.size
    return (size, size - int(np.sum(lower == upper)))


@exercise(
    "12.2",
    "True if TR from the knee bump 0 rad reaches the optimum of the default start "
    "(examples.gait.CLEARANCE_KNEE; cost within 1e-6) on the lesson's grid, else False",
    "solve with initial_guess(problem, clearance_knee=0.0) and compare the costs; the grid matters.",
)
def _ex_12_2():
    problem = step_problem()
    nodes = grid(full=81, fast=41)

    def cost(bump):
        return api.solve(
            problem,
            "tr",
            nodes,
            initial_guess=initial_guess(problem, clearance_knee=bump),
            formulation_options={"accelerations": "variables"},
        ).cost

    return bool(abs(cost(0.0) / cost(CLEARANCE_KNEE) - 1) < 1e-6)


@exercise(
    "12.3",
    "(variables, equality rows, inequality rows) of CD on the suspension at the default grid",
    "two small grids give the affine law; extrapolate to DEFAULT_NODES.",
)
def _ex_12_3():
    transcription = transcribe(suspension_problem(), "cd", DEFAULT_NODES)
    lower, upper = transcription.constraint_bounds()
    return (transcription.layout.size, int(np.sum(lower == upper)), int(np.sum(lower != upper)))


EXERCISES = (
    _ex_12_1,
    _ex_12_2,
    _ex_12_3,
)
