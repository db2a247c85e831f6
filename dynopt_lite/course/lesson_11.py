"""Reference answers of lesson 11 (gait) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .. import api
from ..examples.gait import initial_guess, resimulation_check, step_problem
from . import grid
from .checker import exercise


@cache
def _gait_solution(formulation: str = "hs"):
    problem = step_problem()
    return api.solve(
        problem,
        formulation,
        grid(81, 51),
        initial_guess=initial_guess(problem),
        formulation_options={"accelerations": "variables"},
    )


@exercise(
    "11.1",
    "the fraction of the kinetic energy lost at the heel strike of the lesson's optimum",
    "kinetic energy = total energy minus that at rest, before (old stance foot) and after (new stance foot).",
    rtol=1e-3,
)
def _ex_11_1():
    solution = _gait_solution()
    model = solution.problem.model
    qT, qdT = solution.q[:, -1:], solution.qd[:, -1:]
    q_next, qd_next, _ = (np.asarray(v) for v in model.heel_strike(qT, qdT))

    def kinetic(q, qd):
        return model.total_energy(q, qd)[0] - model.total_energy(q, 0 * qd)[0]

    return float(1 - kinetic(q_next, qd_next) / kinetic(qT, qdT))


@exercise(
    "11.2",
    "the re-simulated landing error (cm) of the TR step on the lesson's grid",
    "examples.gait.resimulation_check(solution)['landing_distance'] is in metres.",
    rtol=0.05,
)
def _ex_11_2():
    return 100 * resimulation_check(_gait_solution("tr"))["landing_distance"]


@exercise(
    "11.3",
    "the Froude number v^2 / (g L) of walking at 1.6 m/s, L the leg length (shank + thigh)",
    "the model's parameters hold l_leg, l_thigh and g.",
    rtol=1e-3,
)
def _ex_11_3():
    p = step_problem().model.parameters
    return 1.6**2 / (p["g"] * (p["l_leg"] + p["l_thigh"]))


EXERCISES = (
    _ex_11_1,
    _ex_11_2,
    _ex_11_3,
)
