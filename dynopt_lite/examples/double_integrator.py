"""The rest-to-rest double integrator: an optimal-control problem with a closed-form optimum.

    minimize  J = integral_0^T u(t)^2 dt
    subject   x'' = u,   x(0) = 0, x'(0) = 0,   x(T) = 1, x'(T) = 0

(x in m, u in N for a unit mass). The model is the oscillator of :mod:`dynopt_lite.models.oscillator`
with m = 1 and no spring, damper or harmonic load, actuated: its residual is x'' - u.

The exact optimum. Pontryagin's conditions with H = u^2 + p1 x' + p2 u give p2' = -p1, p1' = 0 and
u = -p2 / 2: the control is affine in t, u = a + b t. The four boundary conditions fix
a = 6 / T^2, b = -12 / T^3, so

    u*(t) = 6 / T^2 - 12 t / T^3,   x*(t) = 3 t^2 / T^2 - 2 t^3 / T^3,   J* = 12 / T^3.

The costates (the multipliers of the continuous problem) follow in the convention of
:attr:`dynopt_lite.results.Solution.multipliers`: with L = J + integral p_x (x' - v) + p_v (v' - u) dt,
stationarity in u gives p_v = 2 u* and in v gives p_x = -p_v' = 24 / T^3. A transcription's rows of the
equation of motion carry these densities times the weight the discretization gives each row: the
quadrature weight of a collocation row of x'' - u (CD, Newmark, Spline, Hermite), 1 for a velocity
defect integrated over an interval (TR, HS), whose multiplier approximates p_v at the interval.
Shared by the lessons and the tests, which measure every simultaneous formulation's observed order
on it.
"""

from __future__ import annotations

import numpy as np

from ..models.oscillator import Oscillator
from ..problem import Cost, FreeHorizon, Problem
from ..validation import check_finite_scalar

DOUBLE_INTEGRATOR_HORIZON = 1.0


def control_effort(response):
    """Integrand u^2 of the cost, N^2."""
    return response.u[0, :] ** 2


def double_integrator_problem(
    horizon=DOUBLE_INTEGRATOR_HORIZON, cost: Cost | None = None, name: str = "double_integrator"
) -> Problem:
    """Rest-to-rest transfer of a unit mass over 1 m in ``horizon`` seconds with least integral of u^2.

    ``horizon`` is a number (s) or a free horizon (:class:`~dynopt_lite.problem.FreeHorizon`, or
    (lower, start, upper) s); ``cost`` replaces the least-effort cost (for example ``Cost(time=w,
    integral=control_effort)``, time against effort)."""
    model = Oscillator(mass=1.0, damping=0.0, stiffness=0.0, force_amplitude=0.0, actuated=True)
    return Problem(
        model,
        horizon,
        initial_state=([0.0], [0.0]),
        final_state=([1.0], [0.0]),
        cost=Cost(integral=control_effort) if cost is None else cost,
        name=name,
    )


def minimum_time_problem(horizon=None, force_limit: float = 1.0) -> Problem:
    """The same transfer in least time with |u| <= ``force_limit`` (N): bang-bang, T* = 2 / sqrt(force_limit)
    s (full force to the middle, full braking after it). ``horizon``: the free horizon, default
    ``FreeHorizon(0.5, 10, 3)`` s."""
    limit = check_finite_scalar("force_limit (N)", force_limit, positive=True)
    problem = double_integrator_problem(
        FreeHorizon(0.5, 10.0, 3.0) if horizon is None else horizon,
        cost=Cost(time=1.0),
        name="minimum_time_double_integrator",
    )
    return problem.replace(force_bounds=([-limit], [limit]))


def exact_solution(t, horizon: float = DOUBLE_INTEGRATOR_HORIZON) -> dict:
    """The optimum at times ``t`` (s).

    Returns
    -------
    dict
        ``x`` (m), ``xd`` (m/s), ``u`` (= x'', N), the costates ``p_v`` = 2 u*(t) (cost units per
        m/s^2 of the equation v' - u, per second) and ``p_x`` = 24 / T^3 (per m/s of x' - v, per
        second), arrays shaped like ``t``, and the optimal cost ``J`` = 12 / T^3 (N^2 s).
    """
    T = check_finite_scalar("horizon T", horizon, positive=True)
    t = np.asarray(t, dtype=float)
    s = t / T
    u = 6.0 / T**2 - 12.0 * t / T**3
    return {
        "x": 3 * s**2 - 2 * s**3,
        "xd": (6 * s - 6 * s**2) / T,
        "u": u,
        "p_v": 2.0 * u,
        "p_x": np.full_like(t, 24.0 / T**3),
        "J": 12.0 / T**3,
    }


def optimal_cost(horizon: float = DOUBLE_INTEGRATOR_HORIZON) -> float:
    """J* = 12 / T^3 (N^2 s)."""
    return exact_solution(0.0, horizon)["J"]
