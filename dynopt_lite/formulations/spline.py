"""Spline: a uniform cubic B-spline for the displacements (Wang & Arora, Section 6.4).

The displacement is one C2 cubic spline on the uniform grid,

    q(t) = sum_{i=0}^{N+2} c_i B_i(t),

with B_i the cubic B-splines on the knots t_{-3}, ..., t_{N+3} (the grid extended by three spacings
h at each end) and the N + 3 control points c_i (columns of the block c) as variables. At a grid point
t_j only B_j, B_{j+1}, B_{j+2} are nonzero, so q, qd, qdd at the nodes are fixed three-point
combinations of the control points:

    q_j   = (c_j + 4 c_{j+1} + c_{j+2}) / 6
    qd_j  = (c_{j+2} - c_j) / (2 h)
    qdd_j = (c_j - 2 c_{j+1} + c_{j+2}) / h^2

written as sparse basis matrices (N+3, N+1) applied on the right, ``q = c @ B_q``. The equations of
motion R(t_j, q_j, qd_j, qdd_j, u_j; p) = 0 are imposed at the N + 1 grid points: with the 2n
initial conditions, n (N+1) + 2n equations for n (N+3) unknowns, so simulation mode is square.

Decision vector (blocks): c (n, N+3) | u (nu, N+1) | [x (nx, N+1)]
Constraints: eom (n (N+1)) at the grid points | [state_trapezoid (nx N)]
Interpolant: the spline and its first two derivatives (scipy.interpolate.BSpline); u piecewise
linear. The accelerations at the nodes are the spline's, which satisfy R = 0 there.

Order and stability: second order. The spline's acceleration is linear between the nodes, so the
nodal values satisfy exactly qd_{j+1} = qd_j + h (qdd_j + qdd_{j+1}) / 2 and
q_{j+1} = q_j + h qd_j + h^2 (2 qdd_j + qdd_{j+1}) / 6, with R = 0 at every node: the Spline
formulation *is* Newmark's linear-acceleration method (beta = 1/6, gamma = 1/2), for any model
(a test checks this to round-off). It is conditionally stable, omega_max h < 2 sqrt(3) ~ 3.46; its
``resolution_limit`` is the base class's pi / 2 (four grid points per period), inside that limit.
tests/test_orders.py observes the order; benchmarks/README.md has the errors.

First-order states x' = g of the model: the trapezoidal rule x_{k+1} - x_k - h_k/2 (g_k + g_{k+1}) = 0
at the grid points (:func:`.first_order.trapezoidal`), second order like the spline's Newmark
relations.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.interpolate import BSpline

from .. import xp
from . import first_order
from .base import Transcription
from .interpolation import linear

#: cubic B-spline values and derivatives (in units of h^-d) at a knot, on B_j, B_{j+1}, B_{j+2}
KNOT_STENCILS = (np.array([1.0, 4.0, 1.0]) / 6.0, np.array([-0.5, 0.0, 0.5]), np.array([1.0, -2.0, 1.0]))


def basis_matrices(intervals: int, h: float) -> list[sp.csr_matrix]:
    """Sparse (N+3, N+1) matrices B_q, B_qd, B_qdd with ``q = c @ B_q`` etc. at the grid points."""
    N = intervals
    return [
        sp.csr_matrix(sp.diags(list(stencil / h**d), [0, -1, -2], shape=(N + 3, N + 1)))
        for d, stencil in enumerate(KNOT_STENCILS)
    ]


class Spline(Transcription):
    """Uniform cubic B-spline for q, equations of motion at the grid points."""

    name = "spline"
    order = 2

    def declare(self):
        self.layout.add("c", self.n, self.nodes + 2)
        self.force_block(self.nodes)
        first_order.declare(self)
        # the fixed maps control points -> q, qd, qdd at the nodes (built once)
        self.basis = basis_matrices(self.N, self.h)
        self.knots = self.h * np.arange(-3, self.N + 4)

    def node_values(self, z, p):
        """q, qd, qdd at the grid points from the control points (the three formulas above)."""
        c = self.layout.view(z, "c")
        q, qd, qdd = (xp.matmul_right(c, B) for B in self.basis)
        return q, qd, qdd, self.forces(z)

    def defects(self, z, p):
        """The equations of motion at the N + 1 grid points (Section 6.4)."""
        q, qd, qdd, u = self.node_values(z, p)
        eom = self.equations_of_motion(self.t, q, qd, qdd, u, p, x=first_order.states(self, z))
        return [eom] + first_order.trapezoidal(self, z, p, (q, qd, qdd, u))

    def trajectory_variables(self, trajectory):
        """Control points whose spline interpolates q at the nodes and qd at t_0 and t_N.

        The N + 3 conditions (N + 1 values, 2 end slopes) make a square sparse system: the classical
        clamped cubic spline interpolant.
        """
        values = super().trajectory_variables(trajectory)
        q, qd = values["q"], values["qd"]
        B_q, B_qd = self.basis[0], self.basis[1]
        A = sp.vstack([B_q.T, B_qd.T[[0, -1]]]).tocsc()
        rhs = np.vstack([np.asarray(q).T, np.asarray(qd)[:, [0, -1]].T])
        values["c"] = spla.spsolve(A, rhs).reshape(self.N + 3, self.n).T
        return values

    def interpolant(self, z):
        """The spline q(t) with its derivatives (scipy BSpline); u linear."""
        c = np.real(np.asarray(self.layout.view(np.asarray(z), "c")))
        spline = BSpline(self.knots, c.T, 3)
        velocity, acceleration = spline.derivative(1), spline.derivative(2)
        u = self.forces(np.asarray(z))
        force = linear(self.t, u) if u is not None else None

        def at(t):
            t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.T)
            return (spline(t).T, velocity(t).T, acceleration(t).T, force(t) if force is not None else None)

        return at
