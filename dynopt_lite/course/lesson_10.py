"""Reference answers of lesson 10 (arm) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .. import api
from ..examples.arm import initial_guess, lifting_problem
from ..guesses import time_scaled_guess
from ..models.arm import mass_matrix
from . import grid
from .checker import exercise


@cache
def _arm_solution(load_mass: float = 2.0, duration: float = 1.0):
    problem = lifting_problem(load_mass=load_mass, duration=duration)
    options = {"accelerations": "variables"}
    nodes = grid(full=21, fast=11)
    if (load_mass, duration) == (2.0, 1.0):
        return api.solve(problem, "tr", nodes, initial_guess=initial_guess(problem), formulation_options=options)
    base = _arm_solution()
    if duration != 1.0:
        start = time_scaled_guess(base, problem)
    else:
        start = base
    return api.solve(problem, "tr", nodes, initial_guess=start, formulation_options=options)


@exercise(
    "10.1",
    "(the name of the joint (arm.coordinate_names) with the smallest diagonal entry of M at the lift's "
    "initial posture, that entry in kg m^2), 2 kg load",
    "build M at problem.initial_state[0] column by column from inverse_dynamics (section 2) and take the "
    "smallest diagonal entry; which segment turns about its own long axis, with the load on it?",
    rtol=1e-6,
)
def _ex_10_1():
    problem = lifting_problem()
    q0 = np.asarray(problem.initial_state[0], dtype=float)
    diagonal = np.diag(mass_matrix(q0, 2.0))
    return (problem.model.coordinate_names[int(np.argmin(diagonal))], float(diagonal.min()))


@exercise(
    "10.2",
    "the effort of the 4 kg lift divided by that of the 2 kg lift (TR, the lesson's grid)",
    "warm start the 4 kg solve from the 2 kg optimum; the effort is quadratic in the torques.",
    rtol=0.01,
)
def _ex_10_2():
    return _arm_solution(4.0).cost / _arm_solution().cost


@exercise(
    "10.3",
    "the effort of the 1.5 s lift divided by that of the 1 s lift (TR, the lesson's grid)",
    "warm start the 1.5 s solve with guesses.time_scaled_guess from the 1 s optimum; the effort is an integral "
    "over the whole (longer) horizon.",
    rtol=0.01,
)
def _ex_10_3():
    return _arm_solution(2.0, 1.5).cost / _arm_solution().cost


EXERCISES = (
    _ex_10_1,
    _ex_10_2,
    _ex_10_3,
)
