"""Reference answers of lesson 07 (second-order formulations II) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..api import simulate_formulation
from ..examples.oscillator import simulation_problem
from ..models import oscillator_exact
from ..models.suspension import Suspension
from ..stability import is_stable, step_limit
from .checker import exercise
from .shared import isolator_solution


@exercise(
    "07.1",
    "(order of Hermite's q, order of Hermite's qdd) at the interval midpoints, 201 -> 401 nodes",
    "evaluate the solution's interpolant at the midpoints and compare with the closed form.",
    atol=0.15,
)
def _ex_07_1():
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for nodes in (201, 401):
        result = simulate_formulation(problem, "hermite", nodes)
        midpoints = (result.t[:-1] + result.t[1:]) / 2
        q, _, qdd, _ = result(midpoints)
        q_exact, _, qdd_exact = oscillator_exact(midpoints, q0, v0, **problem.model.parameters)
        errors.append((np.max(np.abs(q[0] - q_exact)), np.max(np.abs(qdd[0] - qdd_exact))))
    return tuple(float(np.log2(a / b)) for a, b in zip(*errors))


@exercise(
    "07.2",
    "the three boundaries of Hermite's stability in omega h, in increasing order",
    "bisect on 'amplification <= 1' between a stable and an unstable omega h; there are three sign changes below 8.",
    atol=1e-4,
)
def _ex_07_2():
    boundaries, previous = [], None
    for value in np.arange(0.25, 8.0, 0.25):
        state = is_stable("hermite", value)
        if previous is not None and state != previous[1]:
            lower, upper = previous[0], value
            while upper - lower > 1e-5:
                middle = (lower + upper) / 2
                lower, upper = (middle, upper) if is_stable("hermite", middle) == previous[1] else (lower, middle)
            boundaries.append(float((lower + upper) / 2))
        previous = (value, state)
    return tuple(boundaries)


@exercise(
    "07.3",
    "the Spline step limit (s) of the suspension's starting design",
    "the limit in omega h over the highest natural frequency, from scipy.linalg.eigh(K, M).",
    rtol=1e-3,
)
def _ex_07_3():
    model = Suspension()
    p = model.parameters
    omega_max = np.sqrt(np.max(scipy.linalg.eigh(model.stiffness_matrix(p), model.mass_matrix(p), eigvals_only=True)))
    return step_limit("spline", samples=np.arange(0.25, 5.0, 0.25), tolerance=1e-6) / omega_max


@exercise(
    "07.4",
    "the optimal cost (N) of the nested formulation with beta = 1/6 inside, 101 nodes",
    "solve the nested problem itself, formulation_options={'beta': 1/6}; its cost is the peak transmitted "
    "force at the grid points, N.",
    rtol=1e-5,
)
def _ex_07_4():
    return isolator_solution("spline", 101).cost


EXERCISES = (
    _ex_07_1,
    _ex_07_2,
    _ex_07_3,
    _ex_07_4,
)
