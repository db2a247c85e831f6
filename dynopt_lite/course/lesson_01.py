"""Reference answers of lesson 01 (the dynamic response problem) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

from .. import api
from ..examples.oscillator import isolator_problem
from ..problem import PathConstraint
from .checker import exercise
from .shared import isolator_solution


@exercise(
    "01.1",
    "(peak force at the 0.4 m limit, peak force at the 0.6 m limit), N, HS at 101 nodes",
    "solve isolator_problem(displacement_limit=...) with HS on 101 nodes; more room should cost less force.",
    rtol=1e-4,
)
def _ex_01_1():
    return (isolator_solution("hs", 101, 0.4).cost, isolator_solution("hs", 101, 0.6).cost)


@exercise(
    "01.2",
    "the peak force (N) of your best feasible grid design",
    "keep only designs with max |q| <= the limit; a fine enough grid comes within 5 % above the optimum.",
    rtol=0.025 / 1.025,
)
def _ex_01_2():
    # right: between the verified optimum and 5 % above it (the midpoint, +- 2.5 % of the optimum)
    return 1.025 * isolator_solution("hs", 101).verify().peak


@exercise(
    "01.3",
    "the relative increase of the optimal peak force caused by the acceleration limit",
    "a_max is 0.9 times the largest |qdd| of the HS optimum at its nodes; compare the two optimal costs.",
    rtol=0.01,
)
def _ex_01_3():
    reference = isolator_solution("hs", 101)
    a_max = 0.9 * float(np.max(np.abs(reference.qdd)))
    problem = isolator_problem()
    acceleration = PathConstraint("acceleration", lambda r: r.qdd[0, :], -a_max, a_max)
    limited = problem.replace(path_constraints=(*problem.path_constraints, acceleration))
    return api.solve(limited, "hs", 101, initial_guess=reference).cost / reference.cost - 1


EXERCISES = (
    _ex_01_1,
    _ex_01_2,
    _ex_01_3,
)
