"""Reference answers of lesson 14 (how fine a grid?) for :func:`dynopt_lite.course.check`.

Both exercises ask for a function the student writes; the check calls it and the library's own
rows on random arguments (:func:`~dynopt_lite.course.checker.function_verdict`):

* 14.1, the mean residual of the equations of motion per interval, against the ``residual`` rows of
  :meth:`dynopt_lite.Solution.error_estimate` on random simulations of the oscillator (a random
  formulation on a random graded grid);
* 14.2, the number of parts each interval is split into, against
  :func:`dynopt_lite.refine.split_counts` on random estimates, tolerances and orders.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..api import simulate_formulation
from ..examples.oscillator import simulation_problem
from ..refine import split_counts
from .checker import exercise

#: formulations whose simulations of the oscillator the check of 14.1 draws from
SIMULATED = ("tr", "hs", "newmark", "cd", "hermite", "spline")


def _simulation_inputs(rng):
    # one simulation of the oscillator: a random formulation on a graded grid t = T s^g of 21 to 41 points
    # (the check's own draw: the library's note that a coarse draw under-resolves the mode is not the student's)
    problem = simulation_problem()
    formulation = SIMULATED[int(rng.integers(len(SIMULATED)))]
    s = np.linspace(0.0, 1.0, int(rng.integers(21, 42)))
    grid = problem.horizon * s ** rng.uniform(1.0, 1.3)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*too coarse for the fastest mode", category=UserWarning)
        return (simulate_formulation(problem, formulation, grid),)


@exercise(
    "14.1",
    "your function mean_residual(solution) -> array (n, N): the mean |R| of each equation of motion over "
    "each interval along solution.interpolant, by the 7-point Gauss-Legendre rule on every interval",
    "map numpy.polynomial.legendre.leggauss(7) from [-1, 1] to [t_k, t_k+1]; the mean is the integral over h_k. "
    "The residual is solution.problem.model.residual(t, q, qd, qdd, u, p) with "
    "p = solution.problem.parameters(solution.design_vector).",
    rtol=1e-8,
    atol=1e-12,
    inputs=_simulation_inputs,
    trials=3,
)
def _ex_14_1():
    def library_rows(solution):
        # the library's rows: the mean residual of the error estimate
        return solution.error_estimate().residual

    return library_rows


def _split_inputs(rng):
    # estimates spread over ten decades around a tolerance, and the order of TR/CD/Newmark or HS/Hermite
    size = int(rng.integers(5, 40))
    tolerance = 10 ** rng.uniform(-8, -2)
    estimate = tolerance * 10 ** rng.uniform(-5, 5, size=size)
    return estimate, tolerance, int(rng.choice([2, 4]))


@exercise(
    "14.2",
    "your function split_counts(estimate, tolerance, order) -> the integer number of parts of every interval "
    "(1 where it is kept), by the rule of section 2",
    "aim every part at SAFETY times the tolerance with an error that falls as h^(order + 1); keep whole where "
    "the estimate meets the tolerance, otherwise at least 2 and at most MAX_SPLIT (both from dynopt_lite.refine).",
    inputs=_split_inputs,
    trials=20,
)
def _ex_14_2():
    def library_rule(estimate, tolerance, order):
        # the library's splitting rule
        return split_counts(estimate, tolerance, order)

    return library_rule


EXERCISES = (
    _ex_14_1,
    _ex_14_2,
)
