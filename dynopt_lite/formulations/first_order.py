"""First-order states in the simultaneous formulations: the discretization rules, written once.

A model may declare nx first-order states x' = g(t, q, qd, x, u; p) (:meth:`Model.state_derivative`).
Every simultaneous formulation represents x by its values at the N + 1 grid points and discretizes it
by the first-order rule of its own order, on interval k = 0..N-1 of width h_k = t_{k+1} - t_k:

* trapezoidal rule (second order: TR, CD, Newmark, Spline), g_k = g at grid point k from the
  formulation's node values,

      x_{k+1} - x_k - h_k / 2 (g_k + g_{k+1}) = 0                                  ("state_trapezoid")

* Hermite-Simpson rule (fourth order: HS, Hermite), with the midpoint values x_m as variables and g_m
  = g at t_m = (t_k + t_{k+1}) / 2 from the formulation's midpoint values (HS: its midpoint variables;
  Hermite: its cubic q, the cubic's derivative and its linear forces at t_m, :func:`cubic_midpoint`,
  :func:`cubic_hermite_simpson`),

      x_m - (x_k + x_{k+1}) / 2 - h_k / 8 (g_k - g_{k+1}) = 0                        ("state_midpoint")
      x_{k+1} - x_k - h_k / 6 (g_k + 4 g_m + g_{k+1}) = 0                            ("state_simpson")

Blocks (added by :func:`declare`): x (nx, N+1) [| x_mid (nx, N)], bounded by ``Problem.state_bounds``.
Interpolants (:func:`state_interpolant`): trapezoidal, x' linear between g_k and g_{k+1} (x
quadratic); Hermite-Simpson, the cubic through x_k, x_{k+1} with slopes g_k, g_{k+1} (it passes
through x_m with slope g_m when the two defects hold). Where a formulation needs x inside an interval
(Hermite's Gauss points) it takes the same cubic (:func:`cubic_points`, :func:`cubic_states`).

Every function here does nothing (returns an empty list, None or the input) for a model without
first-order states, so the formulations call them unconditionally.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .. import xp
from .interpolation import cubic_hermite, hermite_basis, piecewise_polynomial_from_nodes

#: the rule of each order of a formulation (the rule keeps the formulation's order)
RULES = ("trapezoidal", "hermite-simpson")


def declare(transcription, midpoints: bool = False) -> None:
    """Add the blocks x (nx, N+1) and, with ``midpoints``, x_mid (nx, N) with the state bounds."""
    nx = transcription.model.nx
    if not nx:
        return
    lower, upper = transcription.problem.state_bounds
    transcription.layout.add("x", nx, transcription.nodes, lower, upper)
    if midpoints:
        transcription.layout.add("x_mid", nx, transcription.nodes - 1, lower, upper)


def states(transcription, z, block: str = "x"):
    """The block ``block`` of z ("x" or "x_mid"), or None for a model without first-order states."""
    return transcription.layout.view(z, block) if transcription.model.nx else None


def _time_scaled(transcription, value, z, power: int = 1):
    """``value`` times r^power with a free horizon's ratio r = T / T_0 (:class:`.base.Transcription`;
    ``value`` itself for an object without a free horizon)."""
    scale = getattr(transcription, "time_scaled", None)
    return value if scale is None else scale(value, z, power)


def _times(transcription, z, t=None):
    """The times the model sees (:meth:`.base.Transcription.times`; the grid ``t`` of an object
    without a free horizon)."""
    times = getattr(transcription, "times", None)
    if times is None:
        return transcription.t if t is None else t
    return times(z) if t is None else times(z, t)


def rates(model, t, q, qd, x, u, p):
    """g(t, q, qd, x, u; p), block (nx, K)."""
    return model.state_derivative(t, q, qd, x, u, p)


def trapezoidal(transcription, z, p, node) -> list:
    """The defect group "state_trapezoid" (nx N rows) at the formulation's node values ``node`` =
    (q, qd, qdd, u) (what its ``node_values`` returns)."""
    model = transcription.model
    if not model.nx:
        return []
    t = transcription.t
    q, qd, _, u = node
    x = states(transcription, z)
    # a free horizon's ratio r: the rule on the reference widths for r g (the base class's docstring)
    g = _time_scaled(transcription, rates(model, _times(transcription, z), q, qd, x, u, p), z)
    h = np.diff(t)
    defect = x[:, 1:] - x[:, :-1] - xp.scale_columns(g[:, :-1] + g[:, 1:], h / 2)
    return [("state_trapezoid", xp.flatten(defect), np.repeat(t[1:], model.nx))]


def hermite_simpson(transcription, z, p, node, mid) -> list:
    """The defect groups "state_midpoint" and "state_simpson" (nx N rows each), with the
    formulation's node values ``node`` = (q, qd, qdd, u) and midpoint values ``mid`` = (t_mid, q_mid,
    qd_mid, u_mid) (q_mid, qd_mid (n, N), u_mid (nu, N) or None)."""
    model = transcription.model
    if not model.nx:
        return []
    t = transcription.t
    q, qd, _, u = node
    t_mid, q_mid, qd_mid, u_mid = mid
    x, x_m = states(transcription, z), states(transcription, z, "x_mid")
    g = _time_scaled(transcription, rates(model, _times(transcription, z), q, qd, x, u, p), z)
    g_m = _time_scaled(transcription, rates(model, t_mid, q_mid, qd_mid, x_m, u_mid, p), z)
    h = np.diff(t)
    times = np.repeat(t[1:], model.nx)
    midpoint = x_m - (x[:, :-1] + x[:, 1:]) / 2 - xp.scale_columns(g[:, :-1] - g[:, 1:], h / 8)
    simpson = x[:, 1:] - x[:, :-1] - xp.scale_columns(g[:, :-1] + 4 * g_m + g[:, 1:], h / 6)
    return [("state_midpoint", xp.flatten(midpoint), times), ("state_simpson", xp.flatten(simpson), times)]


def cubic_midpoint(t, q, qd):
    """(q_m, qd_m) (n, N): the cubic Hermite through (q_k, qd_k), (q_{k+1}, qd_{k+1}) and its
    derivative at every interval's midpoint,
    q_m = (q_k + q_{k+1}) / 2 + h_k / 8 (qd_k - qd_{k+1}),
    qd_m = 3 / (2 h_k) (q_{k+1} - q_k) - (qd_k + qd_{k+1}) / 4."""
    h = np.diff(np.asarray(t, dtype=float))
    q_m = (q[:, :-1] + q[:, 1:]) / 2 + xp.scale_columns(qd[:, :-1] - qd[:, 1:], h / 8)
    qd_m = xp.scale_columns(q[:, 1:] - q[:, :-1], 1.5 / h) - (qd[:, :-1] + qd[:, 1:]) / 4
    return q_m, qd_m


def cubic_points(t, x, g, fractions):
    """The cubic Hermite through (x_k, g_k), (x_{k+1}, g_{k+1}) at the fractions s_c of every interval
    (t_k + s_c h_k): block (nx, P N), ordered interval by interval (P = len(fractions))."""
    t = np.asarray(t, dtype=float)
    h = np.diff(t)
    N, P = h.size, len(fractions)
    basis = hermite_basis(fractions)[0]  # (P, 4): coefficients x_k, h g_k, x_{k+1}, h g_{k+1}
    rows = np.concatenate([np.repeat(np.arange(N), P), np.repeat(np.arange(N) + 1, P)])
    cols = np.tile(np.arange(P * N), 2)
    from_x = sp.csr_matrix(
        (np.concatenate([np.tile(basis[:, 0], N), np.tile(basis[:, 2], N)]), (rows, cols)), shape=(N + 1, P * N)
    )
    h_points = np.repeat(h, P)
    from_g = sp.csr_matrix(
        (np.concatenate([np.tile(basis[:, 1], N) * h_points, np.tile(basis[:, 3], N) * h_points]), (rows, cols)),
        shape=(N + 1, P * N),
    )
    return xp.matmul_right(x, from_x) + xp.matmul_right(g, from_g)


def _nodal_cubic(transcription, z):
    """(q, qd, u) of a formulation whose q is the cubic Hermite through its nodal blocks q and qd and
    whose forces are linear between the nodes (Hermite)."""
    view = transcription.layout.view
    return view(z, "q"), view(z, "qd"), transcription.forces(z)


def cubic_hermite_simpson(transcription, z, p) -> list:
    """:func:`hermite_simpson` for a formulation with a cubic Hermite q through its nodal q, qd and
    linear forces (Hermite): the midpoint values from :func:`cubic_midpoint`, u_m the nodal mean."""
    if not transcription.model.nx:
        return []
    t = transcription.t
    q, qd, u = _nodal_cubic(transcription, z)
    q_m, v_m = cubic_midpoint(t, q, _time_scaled(transcription, qd, z))  # r qd on the reference widths
    qd_m = _time_scaled(transcription, v_m, z, -1)
    u_m = (u[:, :-1] + u[:, 1:]) / 2 if u is not None else None
    t_m = _times(transcription, z, (t[:-1] + t[1:]) / 2)
    return hermite_simpson(transcription, z, p, (q, qd, None, u), (t_m, q_m, qd_m, u_m))


def cubic_states(transcription, z, p, fractions):
    """x at the fractions s_c of every interval (nx, P N) for such a formulation: the cubic through
    (x_k, g_k), (x_{k+1}, g_{k+1}) (:func:`cubic_points`); None without first-order states."""
    if not transcription.model.nx:
        return None
    q, qd, u = _nodal_cubic(transcription, z)
    x = states(transcription, z)
    g = rates(transcription.model, _times(transcription, z), q, qd, x, u, p)
    return cubic_points(transcription.t, x, _time_scaled(transcription, g, z), fractions)


def numeric_states(transcription, z) -> np.ndarray | None:
    """x at the grid points as a real NumPy array (nx, N+1), or None."""
    if not transcription.model.nx:
        return None
    return np.real(np.asarray(states(transcription, np.asarray(z, dtype=float))))


def state_interpolant(transcription, z):
    """Callable t -> x (nx, K) consistent with the formulation's rule (``transcription.state_rule``),
    or None without first-order states."""
    if not transcription.model.nx:
        return None
    t = transcription.t
    z = np.asarray(z, dtype=float)
    p = transcription.design_values(z)
    q, qd, _, u = transcription.numeric_node_values(z)
    x = numeric_states(transcription, z)
    g = np.real(np.asarray(rates(transcription.model, t, q, qd, x, u, p)))
    if transcription.state_rule == "hermite-simpson":
        cubic = cubic_hermite(t, x, g, None, None)
        return lambda times: cubic(times)[0]
    # x' linear between the nodes, x its integral: the "velocity" of the TR-consistent interpolant
    quadratic = piecewise_polynomial_from_nodes(t, x, x, g, None)
    return lambda times: quadratic(times)[1]


class WithStates:
    """A formulation's interpolant t -> (q, qd, qdd, u) that also gives the first-order states,
    ``states(t)`` -> x (nx, K)."""

    def __init__(self, motion, states):
        self.motion, self.states = motion, states

    def __call__(self, t):
        return self.motion(t)


def with_states(transcription, z, motion):
    """``motion`` (the formulation's interpolant) with the first-order states attached
    (:class:`WithStates`), or ``motion`` itself for a model without them."""
    states_at = state_interpolant(transcription, z)
    return motion if states_at is None else WithStates(motion, states_at)


def guess(transcription, trajectory) -> dict:
    """Blocks x (and x_mid, if declared) for a starting point: the trajectory's ``states(t)`` where
    it has them (a Solution's interpolant, a simulation), else the initial values x0 (zeros when not
    fixed), clipped to the state bounds."""
    model = transcription.model
    if not model.nx:
        return {}
    problem = transcription.problem
    x0 = problem.initial_states if problem.initial_states is not None else np.zeros(model.nx)
    at = getattr(trajectory, "states", None)
    lower, upper = problem.state_bounds
    values = {}
    for block, times in (("x", transcription.t), ("x_mid", (transcription.t[:-1] + transcription.t[1:]) / 2)):
        if block not in transcription.layout.blocks:
            continue
        x = np.asarray(at(times), dtype=float) if at is not None else np.repeat(x0[:, None], times.size, axis=1)
        values[block] = np.clip(x, lower[:, None], upper[:, None])
    return values


def refuse(formulation: str, problem) -> None:
    """A clear error for a formulation that does not take first-order states."""
    model = problem.model
    if model.nx:
        raise ValueError(
            f"formulation {formulation!r} does not take first-order states; model {model.name!r} has "
            f"{', '.join(model.state_names)}: use a simultaneous formulation (tr, hs, cd, newmark, hermite, spline)"
        )
