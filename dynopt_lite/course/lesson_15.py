"""Reference answers of lesson 15 (free final time and first-order states) for :func:`dynopt_lite.course.check`.

* 15.1 and 15.2 ask for a function the student writes; the check calls it and the library's own rows on
  random arguments (:func:`~dynopt_lite.course.checker.function_verdict`): the defects of the
  trapezoidal rule (15.1) and of the Hermite-Simpson pair (15.2) for first-order states, against
  :func:`dynopt_lite.formulations.first_order.trapezoidal` and
  :func:`~dynopt_lite.formulations.first_order.hermite_simpson` on random non-uniform grids;
* 15.3, the optimal final time of the double integrator with the cost w T + integral u^2 dt, against
  the library's HS solve of that free-horizon problem.
"""

from __future__ import annotations

import numpy as np

from ..api import solve
from ..examples.double_integrator import control_effort, double_integrator_problem
from ..formulations import first_order
from ..formulations.base import Layout
from ..models.base import Model
from ..problem import Cost, FreeHorizon, Problem
from .checker import exercise

#: the time weight w of exercise 15.3 (cost units per s)
TIME_WEIGHT = 4.0


class _Tabulated(Model):
    """A model whose rates g are given numbers (node values, then midpoint values): the library's rules
    evaluated on arbitrary (t, x, g) without a formulation around them."""

    name = "tabulated"
    parameters = {}

    def __init__(self, g, g_mid=None):
        self.state_names = tuple(f"x{i}" for i in range(np.shape(g)[0]))
        self.g, self.g_mid = np.asarray(g, dtype=float), g_mid

    def residual(self, t, q, qd, qdd, u, p, x=None):
        return np.zeros((0, len(t)))

    def state_derivative(self, t, q, qd, x, u, p):
        return self.g if np.shape(x)[1] == self.g.shape[1] else np.asarray(self.g_mid, dtype=float)


def _grid(t, x, g, g_mid=None, x_mid=None):
    """The object the rules of :mod:`dynopt_lite.formulations.first_order` read: model, t, layout."""
    grid = type("Grid", (), {})()
    grid.model, grid.t, grid.layout = _Tabulated(g, g_mid), np.asarray(t, dtype=float), Layout()
    nx, points = np.shape(x)
    grid.layout.add("x", nx, points)
    blocks = {"x": np.asarray(x, dtype=float)}
    if x_mid is not None:
        grid.layout.add("x_mid", nx, points - 1)
        blocks["x_mid"] = np.asarray(x_mid, dtype=float)
    return grid, grid.layout.pack(blocks)


def _unflatten(rows, nx):
    # the library's rows are column by column (interval by interval, nx entries each): back to (nx, N)
    return np.reshape(rows, (-1, nx)).T


def library_trapezoid(t, x, g):
    """The library's "state_trapezoid" rows for states x (nx, N+1) with rates g (nx, N+1) on grid t, (nx, N)."""
    grid, z = _grid(t, x, g)
    empty = np.zeros((0, len(t)))
    ((_, rows, _),) = first_order.trapezoidal(grid, z, {}, (empty, empty, empty, None))
    return _unflatten(rows, np.shape(x)[0])


def library_hermite_simpson(t, x, x_mid, g, g_mid):
    """The library's ("state_midpoint", "state_simpson") rows, stacked (2, nx, N)."""
    grid, z = _grid(t, x, g, g_mid, x_mid)
    empty = np.zeros((0, len(t)))
    t_mid = (np.asarray(t)[:-1] + np.asarray(t)[1:]) / 2
    node, mid = (empty, empty, empty, None), (t_mid, empty[:, 1:], empty[:, 1:], None)
    groups = first_order.hermite_simpson(grid, z, {}, node, mid)
    return np.stack([_unflatten(rows, np.shape(x)[0]) for _, rows, _ in groups])


def _random_grid(rng):
    # a random non-uniform grid of 4 to 12 points on [0, T], and 1 to 3 states with their rates
    points, nx = int(rng.integers(4, 13)), int(rng.integers(1, 4))
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, points - 1))])
    return t, rng.standard_normal((nx, points)), rng.standard_normal((nx, points))


@exercise(
    "15.1",
    "your function trapezoid_defects(t, x, g) -> array (nx, N): the trapezoidal rule's defect of every "
    "interval for states x (nx, N+1) with rates g (nx, N+1) on the grid t (N+1 times, s, not uniform)",
    "one row per state and interval: x_{k+1} - x_k - h_k / 2 (g_k + g_{k+1}), with h_k = t_{k+1} - t_k.",
    rtol=1e-12,
    atol=1e-12,
    inputs=_random_grid,
    trials=10,
)
def _ex_15_1():
    return library_trapezoid  # the library's rule (TR, CD, Newmark, Spline)


def _hermite_simpson_inputs(rng):
    t, x, g = _random_grid(rng)
    nx, intervals = x.shape[0], t.size - 1
    return t, x, rng.standard_normal((nx, intervals)), g, rng.standard_normal((nx, intervals))


@exercise(
    "15.2",
    "your function hermite_simpson_defects(t, x, x_mid, g, g_mid) -> array (2, nx, N): the midpoint defect "
    "[0] and the Simpson defect [1] of every interval, for node values x, g (nx, N+1) and midpoint values "
    "x_mid, g_mid (nx, N) on the grid t (N+1 times, s, not uniform)",
    "[0]: x_m - (x_k + x_{k+1}) / 2 - h_k / 8 (g_k - g_{k+1}); [1]: x_{k+1} - x_k - h_k / 6 (g_k + 4 g_m + g_{k+1}).",
    rtol=1e-12,
    atol=1e-12,
    inputs=_hermite_simpson_inputs,
    trials=10,
)
def _ex_15_2():
    return library_hermite_simpson  # the library's rule (HS, Hermite)


def time_and_effort_problem(weight: float = TIME_WEIGHT) -> Problem:
    """x'' = u from rest at 0 to rest at 1 m, no force bounds, minimize weight T + integral u^2 dt (T free)."""
    return double_integrator_problem(
        FreeHorizon(0.2, 10.0, 2.0), cost=Cost(time=weight, integral=control_effort), name="time_and_effort"
    )


@exercise(
    "15.3",
    f"the optimal final time T* (s) of the rest-to-rest double integrator (x: 0 -> 1 m, no force bounds) "
    f"with the cost {TIME_WEIGHT:g} T + integral u^2 dt",
    "at fixed T the optimal effort is J(T) = 12 / T^3 (lesson 05); at the free optimum the Hamiltonian at T, "
    "dJ/dT, equals minus the time weight.",
    rtol=1e-6,
)
def _ex_15_3():
    solution = solve(time_and_effort_problem(), "hs", 21)  # the cubic optimum lies in HS's space
    if not solution.success:
        raise RuntimeError(f"15.3: the reference solve failed: {solution.message}")
    return solution.stats["horizon_s"]


EXERCISES = (
    _ex_15_1,
    _ex_15_2,
    _ex_15_3,
)
