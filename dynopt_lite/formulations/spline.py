"""Spline: a cubic B-spline for the displacements (Wang & Arora, Section 6.4), on any grid.

The displacement is one C2 cubic spline with the grid points as its knots,

    q(t) = sum_{i=0}^{N+2} c_i B_i(t),

with B_i the cubic B-splines of the knot vector t_0 - 3 h_0, t_0 - 2 h_0, t_0 - h_0, t_0, ..., t_N,
t_N + h_{N-1}, t_N + 2 h_{N-1}, t_N + 3 h_{N-1} (the grid, uniform or not, extended by three spacings of
its end intervals; on [t_0, t_N] the spline space is the C2 piecewise cubics on the grid whatever the
extension) and the N + 3 control points c_i (columns of the block c) as variables. At a grid point t_j
only three B-splines are nonzero, so q, qd, qdd at the nodes are fixed three-point combinations of the
control points, written as sparse basis matrices (N+3, N+1) applied on the right, ``q = c @ B_q``
(:func:`basis_matrices`: the B-spline values at the knots, and the derivatives by the B-spline
derivative recursion c'_i = k (c_{i+1} - c_i) / (u_{i+k+1} - u_{i+1}) down to degree 1). On a uniform
grid they are

    q_j   = (c_j + 4 c_{j+1} + c_{j+2}) / 6
    qd_j  = (c_{j+2} - c_j) / (2 h)
    qdd_j = (c_j - 2 c_{j+1} + c_{j+2}) / h^2.

The equations of motion R(t_j, q_j, qd_j, qdd_j, u_j; p) = 0 are imposed at the N + 1 grid points (the
collocation points are the knots): with the 2n initial conditions, n (N+1) + 2n equations for n (N+3)
unknowns, so simulation mode is square.

Decision vector (blocks): c (n, N+3) | u (nu, N+1) | [x (nx, N+1)]
Constraints: eom (n (N+1)) at the grid points | [state_trapezoid (nx N)]
Interpolant: the spline and its first two derivatives (scipy.interpolate.BSpline); u piecewise
linear. The accelerations at the nodes are the spline's, which satisfy R = 0 there.

Order and stability: second order. The spline's acceleration is linear between the knots, so the
nodal values satisfy exactly qd_{j+1} = qd_j + h_j (qdd_j + qdd_{j+1}) / 2 and
q_{j+1} = q_j + h_j qd_j + h_j^2 (2 qdd_j + qdd_{j+1}) / 6 with h_j = t_{j+1} - t_j, with R = 0 at
every node: the Spline formulation *is* Newmark's linear-acceleration method (beta = 1/6,
gamma = 1/2) with the grid's steps, for any model (a test checks this to round-off on uniform and
non-uniform grids). Being one-step, it stays second order on a non-uniform grid, in the widest
interval. It is conditionally stable, omega_max h < 2 sqrt(3) ~ 3.46; its ``resolution_limit`` is the
base class's pi / 2 (four grid points per period), inside that limit. tests/formulations/test_orders.py and
tests/formulations/test_grids.py observe the order; benchmarks/README.md has the errors.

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


def knot_vector(t) -> np.ndarray:
    """The grid ``t`` (N+1,) extended by three spacings of its end intervals at each end (N + 7 knots)."""
    t = np.asarray(t, dtype=float)
    first, last = t[1] - t[0], t[-1] - t[-2]
    steps = np.arange(1, 4)
    return np.concatenate([t[0] - first * steps[::-1], t, t[-1] + last * steps])


def _derivative_map(knots, degree: int) -> sp.csr_matrix:
    """Sparse map from the coefficients of a spline of ``degree`` on ``knots`` to those of its
    derivative (degree - 1 on knots[1:-1]): c'_i = k (c_{i+1} - c_i) / (u_{i+k+1} - u_{i+1})."""
    count = knots.size - degree - 1
    scale = degree / (knots[degree + 1 : degree + count] - knots[1:count])
    return sp.csr_matrix(sp.diags([-scale, scale], [0, 1], shape=(count - 1, count)))


def basis_matrices(t) -> list[sp.csr_matrix]:
    """Sparse (N+3, N+1) matrices B_q, B_qd, B_qdd with ``q = c @ B_q`` etc. at the grid points ``t``."""
    t = np.asarray(t, dtype=float)
    knots = knot_vector(t)
    to_velocity = _derivative_map(knots, 3)
    to_acceleration = _derivative_map(knots[1:-1], 2) @ to_velocity
    values = BSpline.design_matrix(t, knots, 3)
    slopes = BSpline.design_matrix(t, knots[1:-1], 2) @ to_velocity
    curvatures = BSpline.design_matrix(t, knots[2:-2], 1) @ to_acceleration
    return [sp.csr_matrix(matrix.T) for matrix in (values, slopes, curvatures)]


class Spline(Transcription):
    """Cubic B-spline for q with the grid points as knots, equations of motion at the grid points."""

    name = "spline"
    order = 2

    def declare(self):
        self.layout.add("c", self.n, self.nodes + 2)
        self.force_block(self.nodes)
        first_order.declare(self)
        # the fixed maps control points -> q, qd, qdd at the nodes (built once)
        self.basis = basis_matrices(self.t)
        self.knots = knot_vector(self.t)

    def node_values(self, z, p):
        """q, qd, qdd at the grid points from the control points (the three formulas above)."""
        c = self.layout.view(z, "c")
        q, qd, qdd = (self.time_scaled(xp.matmul_right(c, B), z, -d) for d, B in enumerate(self.basis))
        return q, qd, qdd, self.forces(z)

    def defects(self, z, p):
        """The equations of motion at the N + 1 grid points (Section 6.4)."""
        q, qd, qdd, u = self.node_values(z, p)
        eom = self.equations_of_motion(self.times(z), q, qd, qdd, u, p, x=first_order.states(self, z))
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
