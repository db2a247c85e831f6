"""Formulation-consistent interpolants of a discrete solution (NumPy only).

Every interpolant is a callable ``t -> (q, qd, qdd, u)`` returning blocks (n, K) (u: (nu, K) or None)
for an array of times t in [0, T].
"""

from __future__ import annotations

import numpy as np


def _interval(t_nodes, t):
    t = np.atleast_1d(np.asarray(t, dtype=float))
    k = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(t_nodes) - 2)
    return t, k, t - t_nodes[k], t_nodes[k + 1] - t_nodes[k]


def linear(t_nodes, values):
    """Piecewise linear interpolant of a block (m, N+1) at the nodes: callable t -> (m, K)."""
    values = np.asarray(values)

    def at(t):
        t, k, tau, h = _interval(t_nodes, t)
        s = tau / h
        return values[:, k] * (1 - s) + values[:, k + 1] * s

    return at


def piecewise_polynomial_from_nodes(t_nodes, q, qd, qdd, u):
    """TR-consistent interpolant: qdd and u linear, qd quadratic and q cubic between the nodes.

    qd(tau) = qd_k + qdd_k tau + (qdd_{k+1} - qdd_k) tau^2 / (2 h), and q its integral from q_k;
    at tau = h these reproduce the trapezoidal relations, hence the nodes, exactly.
    """
    force = linear(t_nodes, u) if u is not None else None

    def at(t):
        t, k, tau, h = _interval(t_nodes, t)
        a0, a1 = qdd[:, k], qdd[:, k + 1]
        slope = (a1 - a0) / h
        acc = a0 + slope * tau
        vel = qd[:, k] + a0 * tau + slope * tau**2 / 2
        pos = q[:, k] + qd[:, k] * tau + a0 * tau**2 / 2 + slope * tau**3 / 6
        return pos, vel, acc, (force(t) if force is not None else None)

    return at


def hermite_basis(s) -> np.ndarray:
    """Cubic Hermite basis and its s-derivatives at the points ``s`` of [0, 1]:

        H00 = 2s^3 - 3s^2 + 1,  H10 = s^3 - 2s^2 + s,  H01 = -2s^3 + 3s^2,  H11 = s^3 - s^2

    Returns
    -------
    ndarray, shape (3, len(s), 4)
        ``[d, c, j]``: d-th derivative in s of basis function j at point c, for the coefficients
        j = (q_k, h qd_k, q_{k+1}, h qd_{k+1}) of the interval.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    values = [2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2]
    slopes = [6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s]
    curvatures = [12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2]
    return np.array([np.stack(values, axis=-1), np.stack(slopes, axis=-1), np.stack(curvatures, axis=-1)])


def cubic_hermite(t_nodes, q, qd, qdd_nodes, u):
    """q cubic Hermite through (q_k, qd_k) (:func:`hermite_basis`); qd and qdd its derivatives, except
    that qdd is the linear interpolant of ``qdd_nodes`` when given; u linear."""
    force = linear(t_nodes, u) if u is not None else None
    acc_linear = linear(t_nodes, qdd_nodes) if qdd_nodes is not None else None

    def at(t):
        t, k, tau, h = _interval(t_nodes, t)
        basis = hermite_basis(tau / h)  # (derivative, point, coefficient)
        coefficients = (q[:, k], h * qd[:, k], q[:, k + 1], h * qd[:, k + 1])

        def derivative(d):
            """d-th time derivative: the s-derivative divided by h^d."""
            return sum(basis[d][:, j] * c for j, c in enumerate(coefficients)) / h**d

        acc = acc_linear(t) if acc_linear is not None else derivative(2)
        return derivative(0), derivative(1), acc, (force(t) if force is not None else None)

    return at


def _quadratic(values_node, values_mid, k, s):
    """Quadratic through (node k, midpoint k, node k+1) at s = tau / h in [0, 1]."""
    a, m, b = values_node[:, k], values_mid[:, k], values_node[:, k + 1]
    return a * (1 - s) * (1 - 2 * s) + 4 * m * s * (1 - s) + b * s * (2 * s - 1)


def hermite_simpson(t_nodes, node, mid):
    """HS-consistent interpolant (Kelly 2017, Section 4.3): with f = d/dt of each state and f
    quadratic through its node, midpoint and node values, the state is the cubic
    x(tau) = x_k + f_k tau + (-3 f_k + 4 f_m - f_{k+1}) tau^2 / (2 h) + (2 f_k - 4 f_m + 2 f_{k+1}) tau^3 / (3 h^2).

    node, mid : lists (q, qd, qdd, u) at the nodes (n, N+1) and midpoints (n, N); u may be None.
    """
    q, qd, qdd, u = node
    _, qd_m, qdd_m, u_m = mid

    def state(x, f, f_m, k, tau, h):
        f0, fm, f1 = f[:, k], f_m[:, k], f[:, k + 1]
        return (
            x[:, k]
            + f0 * tau
            + (-3 * f0 + 4 * fm - f1) * tau**2 / (2 * h)
            + (2 * f0 - 4 * fm + 2 * f1) * tau**3 / (3 * h**2)
        )

    def at(t):
        t, k, tau, h = _interval(t_nodes, t)
        s = tau / h
        pos = state(q, qd, qd_m, k, tau, h)
        vel = state(qd, qdd, qdd_m, k, tau, h)
        acc = _quadratic(qdd, qdd_m, k, s)
        force = _quadratic(u, u_m, k, s) if u is not None else None
        return pos, vel, acc, force

    return at
