"""Reference answers of lesson 09 (suspension design) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import scipy.linalg

from ..examples.suspension import starting_design, suspension_problem
from ..results import check_design
from .checker import exercise


@cache
def _suspension_start():
    problem = suspension_problem()
    return problem, starting_design(problem)


@exercise(
    "09.1",
    "(seat sag, front sag, rear sag) of the starting design, m",
    "each sag is a static load over a spring stiffness; model.static_sag(design) measures them.",
    rtol=1e-6,
)
def _ex_09_1():
    problem, design = _suspension_start()
    return tuple(float(value) for value in problem.model.static_sag(design))


@exercise(
    "09.2",
    "the highest undamped natural frequency (Hz) of the starting design",
    "scipy.linalg.eigh(K, M) gives omega^2; f = omega / (2 pi).",
    rtol=1e-4,
)
def _ex_09_2():
    problem, design = _suspension_start()
    model = problem.model
    omega2 = scipy.linalg.eigh(model.stiffness_matrix(design), model.mass_matrix(), eigvals_only=True)
    return float(np.sqrt(np.max(omega2)) / (2 * np.pi))


@exercise(
    "09.3",
    "the peak seat acceleration on the 0.03 m bump divided by that on the benchmark's bump (any design)",
    "the model is linear and starts at rest: how do the responses scale with the road?",
    rtol=1e-4,
)
def _ex_09_3():
    problem, design = _suspension_start()
    vector = [design[name] for name in problem.design_names]
    return check_design(suspension_problem(h=0.03), vector).peak / check_design(problem, vector).peak


EXERCISES = (
    _ex_09_1,
    _ex_09_2,
    _ex_09_3,
)
