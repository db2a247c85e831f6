"""Hermite: piecewise cubic Hermite interpolation with Gauss collocation (Wang & Arora, Section 6.3).

The nodal displacements q_k and velocities qd_k are the trajectory variables. On interval
k = 0..N-1 of width h = h_k = t_{k+1} - t_k, with s = (t - t_k) / h in [0, 1], the displacement is the
cubic Hermite polynomial

    q(s)   =  H00(s) q_k + H10(s) h qd_k + H01(s) q_{k+1} + H11(s) h qd_{k+1}
    H00 = 2s^3 - 3s^2 + 1,  H10 = s^3 - 2s^2 + s,  H01 = -2s^3 + 3s^2,  H11 = s^3 - s^2

so q(t) is C1 on [0, T] by construction, and qd(t) = q'(s) / h, qdd(t) = q''(s) / h^2 are its
derivatives. The equations of motion

    R(t_c, q(t_c), qd(t_c), qdd(t_c), u(t_c); p) = 0,   t_c = t_k + s_c h,  s_c = 1/2 -+ sqrt(3)/6

are imposed at the two Gauss-Legendre points of every interval, with u(t_c) linear between the nodal
forces. Every quantity at a collocation point is a fixed linear combination of the nodal blocks:
``q_c = q @ S_q + qd @ S_qd``, where the sparse stencils S (N+1, 2N) repeat the 2 x 4 matrix of
basis values ``HERMITE_BASIS[d]`` (derivative d = 0, 1, 2 at the two Gauss points) on every interval,
its columns scaled by the interval's own h_k^-d (h_k^(1-d) for the velocities).
Counting: 2n N collocation equations plus the 2n initial conditions for 2n (N+1) unknowns, so
simulation mode is a square system.

Accelerations at the nodes (:meth:`Hermite.node_values`) are *not* the Hermite second derivative,
which jumps at every node (the one-sided values differ by O(h^2)); they are the forward dynamics
of the nodal state, qdd_k solving R(t_k, q_k, qd_k, qdd_k, u_k; p) = 0, i.e. the acceleration the
equations of motion assign to (q_k, qd_k, u_k). It is single-valued, satisfies R = 0 at the grid point as in every
other formulation (point-wise constraints and peak costs on qdd then compare like for like), and it
inherits the nodal accuracy of q and qd.

Decision vector (blocks): q (n, N+1) | qd (n, N+1) | u (nu, N+1)
Constraints: eom (2 n N) at the Gauss points, ordered interval by interval (point 1, point 2)
Interpolant: the cubic Hermite q and its derivatives qd (quadratic) and qdd (linear, discontinuous
at the nodes); it satisfies R = 0 exactly at the Gauss points (u there is the same linear
interpolant). u piecewise linear.

First-order states x' = g of the model: the Hermite-Simpson rule (:func:`.first_order.hermite_simpson`),
fourth order like the nodal q, with x_m as variables and g_m at the midpoint values of the cubic q,
its derivative and the linear forces (:func:`.first_order.cubic_hermite_simpson`). At the Gauss points the
equations of motion and the cost take x from the cubic through (x_k, g_k), (x_{k+1}, g_{k+1})
(:func:`.first_order.cubic_states`), the interpolant of that rule.
Blocks and rows they add: x (nx, N+1), x_mid (nx, N) | state_midpoint, state_simpson (nx N each).

Order: this is collocation of the second-order equations by C1 piecewise cubics at the Gauss points
(a collocation Runge-Kutta-Nystrom method); like Gauss collocation of first-order systems it
superconverges at the nodes, to the order 2s = 4 of the two-point Gauss quadrature (tests/formulations/test_orders.py
observes it; benchmarks/README.md has the errors); between the nodes q is O(h^4) as well, while qdd of
the interpolant is O(h^2). Each interval is one step of a one-step method, so on a non-uniform grid
these orders hold in the widest interval, max h_k (tests/formulations/test_grids.py observes them on graded grids).

Stability: unlike Gauss collocation of the first-order form, it is only conditionally stable. On
qdd = -omega^2 q the one-step amplification has modulus 1 for omega h < 3, exceeds 1 for
3 < omega h < 2 sqrt(3), is 1 again up to omega h = 6 and grows beyond (to 7 + 4 sqrt(3) ~ 13.9 per
step as omega h -> infinity). So h must resolve the model's highest natural frequency: omega_max h < 3
(compare CD: 2; Spline, i.e. linear acceleration: 2 sqrt(3)), which is its ``resolution_limit``
(:mod:`dynopt_lite.gridcheck` warns above it; with two Gauss points per interval, 3 also leaves more
than two collocation points per period of the fastest mode).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .. import xp
from ..problem import Response
from . import first_order
from .base import Transcription
from .interpolation import cubic_hermite, hermite_basis

#: the two Gauss-Legendre points on [0, 1]
GAUSS_POINTS = np.array([0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0])


#: basis values at the Gauss points, (derivative, point, coefficient)
HERMITE_BASIS = hermite_basis(GAUSS_POINTS)


def interval_stencil(left, right, intervals: int) -> sp.csr_matrix:
    """Sparse (N+1, P N) matrix that maps a nodal block to P points inside each interval.

    Column ``P k + c`` (point c of interval k) gets ``left[c]`` from node k and ``right[c]`` from node
    k + 1, so ``block @ stencil`` evaluates sum(left * x_k + right * x_{k+1}) on every interval.
    """
    N = intervals
    left = sp.csr_matrix(np.atleast_2d(left))
    right = sp.csr_matrix(np.atleast_2d(right))
    return sp.csr_matrix(sp.kron(sp.eye(N + 1, N), left) + sp.kron(sp.eye(N + 1, N, k=-1), right))


class Hermite(Transcription):
    """Cubic Hermite interpolation of q, equations of motion at two Gauss points per interval."""

    name = "hermite"
    order = 4
    #: its stability limit omega h < 3 (see the module docstring)
    resolution_limit = 3.0
    state_rule = "hermite-simpson"

    def declare(self):
        n, K, N = self.n, self.nodes, self.N
        self.layout.add("q", n, K)
        self.layout.add("qd", n, K)
        self.force_block(K)
        first_order.declare(self, midpoints=True)
        # d-th time derivative at the Gauss points = q @ from_q[d] + qd @ from_qd[d] (Section 6.3):
        # the basis in s with d/dt = (1/h_k) d/ds, and the velocity coefficients h_k qd_k, h_k qd_{k+1}
        B = HERMITE_BASIS
        h = np.repeat(self.h, GAUSS_POINTS.size)  # the width of the interval of every Gauss point

        def scaled(stencil, power):
            return sp.csr_matrix(stencil @ sp.diags(h**power))

        self.from_q = [scaled(interval_stencil(B[d][:, 0], B[d][:, 2], N), -d) for d in range(3)]
        self.from_qd = [scaled(interval_stencil(B[d][:, 1], B[d][:, 3], N), 1 - d) for d in range(3)]
        self.force_stencil = interval_stencil(1.0 - GAUSS_POINTS, GAUSS_POINTS, N)
        self.t_collocation = (self.t[:-1, None] + self.h[:, None] * GAUSS_POINTS[None, :]).ravel()
        self.gauss_weights = h / 2

    def collocation_values(self, z):
        """(q, qd, qdd, u) at the 2N Gauss points: blocks (n, 2N) (u: (nu, 2N) or None)."""
        q, qd = self.layout.view(z, "q"), self.layout.view(z, "qd")
        v = self.time_scaled(qd, z)  # a free horizon's ratio r (the base class): r qd on the reference widths
        values = [
            self.time_scaled(xp.matmul_right(q, self.from_q[d]) + xp.matmul_right(v, self.from_qd[d]), z, -d)
            for d in range(3)
        ]
        u = self.forces(z)
        u_c = xp.matmul_right(u, self.force_stencil) if u is not None else None
        return values[0], values[1], values[2], u_c

    def node_values(self, z, p):
        """Nodal q and qd (variables) and the forward-dynamics qdd (see the module docstring)."""
        q, qd, u = self.layout.view(z, "q"), self.layout.view(z, "qd"), self.forces(z)
        return q, qd, self.model.solve_accelerations(self.times(z), q, qd, u, p, first_order.states(self, z)), u

    def defects(self, z, p):
        """The equations of motion at the Gauss points (the collocation equations of Section 6.3)."""
        q, qd, qdd, u = self.collocation_values(z)
        x = first_order.cubic_states(self, z, p, GAUSS_POINTS)
        eom = self.equations_of_motion(self.times(z, self.t_collocation), q, qd, qdd, u, p, x=x)
        return [eom] + first_order.cubic_hermite_simpson(self, z, p)

    def integral_terms(self, z, p, fn):
        """Two-point Gauss quadrature at the collocation points, h_k/2 (L(g1) + L(g2)) per interval:
        fourth order like the trajectory (the grid-point trapezoid rule would be second order)."""
        q, qd, qdd, u = self.collocation_values(z)
        x = first_order.cubic_states(self, z, p, GAUSS_POINTS)
        values = fn(Response(self.times(z, self.t_collocation), q, qd, qdd, u, p, x))
        return self.time_scaled(xp.flatten(xp.scale_columns(values, self.gauss_weights)), z)

    def interpolant(self, z):
        """Cubic Hermite q through (q_k, qd_k) with its own derivatives; u linear."""
        z = np.asarray(z)
        q, qd = self.layout.view(z, "q"), self.layout.view(z, "qd")
        return cubic_hermite(self.t, q, qd, None, self.forces(z))
