"""Reference answers of lesson 05 (write a transcription) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

from ..api import solve
from ..examples.double_integrator import double_integrator_problem
from ..problem import Cost
from .checker import exercise


def _double_integrator(weight: float = 0.0):
    problem = double_integrator_problem()
    if weight == 0.0:
        return problem
    return problem.replace(cost=Cost(integral=lambda response: response.u[0, :] ** 2 + weight * response.q[0, :] ** 2))


@exercise(
    "05.1",
    "the optimal cost J_h (N^2 s) of your CD transcription of the double integrator on 21 nodes",
    "impose x_dd = u at all N + 1 nodes with the fictitious nodes at both ends, the boundary velocities by "
    "central differences, and weigh u_j^2 by the trapezoid weights (h / 2 at the two end nodes).",
    rtol=1e-6,
)
def _ex_05_1():
    return solve(_double_integrator(), "cd", 21).cost


@exercise(
    "05.2",
    "(observed cost order of TR, of HS) between 20 and 40 intervals for the cost integral of u^2 + 400 x^2, "
    "the reference an HS solve on 640 intervals",
    "log2(|J_20 - J_ref| / |J_40 - J_ref|) for each formulation; only the cost lines of your functions change.",
    atol=0.15,
)
def _ex_05_2():
    problem = _double_integrator(400.0)
    reference = solve(problem, "hs", 641).cost
    errors = {name: [abs(solve(problem, name, n + 1).cost - reference) for n in (20, 40)] for name in ("tr", "hs")}
    return tuple(float(np.log2(coarse / fine)) for coarse, fine in errors.values())


@exercise(
    "05.3",
    "the (common) value of the multipliers of TR's position defects on 20 intervals",
    "stationarity in x_k makes them all equal; compare their value with the costate p_x = 24 / T^3.",
    rtol=1e-4,
)
def _ex_05_3():
    return float(np.mean(solve(_double_integrator(), "tr", 21).multipliers["defect_q"]))


EXERCISES = (
    _ex_05_1,
    _ex_05_2,
    _ex_05_3,
)
