"""Solves that the references of several lessons share, cached for the session.

:func:`isolator_solution` is the isolator of lessons 00 to 03 and 08 solved once per (formulation, grid,
limit, backend); :func:`nodal_error` and :func:`order` measure a formulation's simulation of the
oscillator against its closed form (lessons 04, 06 and 07).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .. import api
from ..examples.oscillator import isolator_problem, simulation_problem
from ..models import oscillator_exact


@cache
def isolator_solution(formulation: str, nodes: int, limit: float | None = None, backend: str = "casadi"):
    problem = isolator_problem() if limit is None else isolator_problem(displacement_limit=limit)
    return api.solve(problem, formulation, nodes, backend=backend)


def nodal_error(formulation: str, nodes: int, which: int = 0, **options) -> float:
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    result = api.simulate_formulation(problem, formulation, nodes, **options)
    exact = oscillator_exact(result.t, q0, v0, **problem.model.parameters)[which]
    return float(np.max(np.abs((result.q, result.qd)[which][0] - exact)))


def order(formulation: str, coarse: int, fine: int, which: int = 0, **options) -> float:
    return float(
        np.log2(nodal_error(formulation, coarse, which, **options) / nodal_error(formulation, fine, which, **options))
    )
