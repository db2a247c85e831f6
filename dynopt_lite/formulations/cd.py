"""CD: central differences applied directly to the second-order equations (Section 6.1).

Nodal displacements are the only trajectory variables, with one fictitious node before t_0 (at
t_0 - h_0) and one after t_N (at t_N + h_{N-1}), so that every grid point j = 0..N has the three-point
differences on its neighbours, with h- = t_j - t_{j-1} and h+ = t_{j+1} - t_j,

    qd_j  = (h-^2 q_{j+1} + (h+^2 - h-^2) q_j - h+^2 q_{j-1}) / (h- h+ (h- + h+))
    qdd_j = 2 (h- q_{j+1} - (h- + h+) q_j + h+ q_{j-1}) / (h- h+ (h- + h+))

(on a uniform grid the familiar (q_{j+1} - q_{j-1}) / (2 h) and (q_{j+1} - 2 q_j + q_{j-1}) / h^2), and
the equations of motion R(t_j, q_j, qd_j, qdd_j, u_j) = 0 are imposed at all N + 1 grid points
(t_0 included). Velocities at the ends use the fictitious nodes; with the 2n initial conditions the
system is square in simulation mode. The differences are fixed sparse stencils (N+3, N+1) applied on
the right, ``qd = Q @ D_1``.

Order: second. The velocity difference is second order on any grid; the acceleration difference's
leading error is (h+ - h-) q''' / 3, first order where the spacing jumps and O(h^2) on a smoothly
graded grid (t = T g(s) with g smooth and s uniform, so h+ - h- = O(h^2)): there CD stays second order
(tests/formulations/test_grids.py observes it), while an abrupt change of spacing costs an order locally.
First-order states x' = g of the model: the trapezoidal rule x_{k+1} - x_k - h_k/2 (g_k + g_{k+1}) = 0
at the grid points (:func:`.first_order.trapezoidal`), second order like the central differences.

Decision vector (blocks): q (n, N+3) at t_{-1}, t_0, ..., t_N, t_{N+1} | u (nu, N+1) | [x (nx, N+1)]
Constraints: eom (n (N+1)) | [state_trapezoid (nx N)]
Interpolant: cubic Hermite through (q_j, qd_j); qdd and u piecewise linear.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .. import xp
from . import first_order
from .base import Transcription
from .interpolation import cubic_hermite


def difference_stencils(h) -> list[sp.csr_matrix]:
    """Sparse (N+3, N+1) matrices D_1, D_2 of the three-point differences at the N + 1 grid points of
    the intervals ``h`` (N,), on the displacements at t_{-1}, t_0..t_N, t_{N+1}."""
    h = np.asarray(h, dtype=float)
    before, after = np.concatenate([[h[0]], h]), np.concatenate([h, [h[-1]]])  # h-, h+ at each node
    scale = before * after * (before + after)
    slope = (-(after**2) / scale, (after**2 - before**2) / scale, before**2 / scale)
    curvature = (2 * after / scale, -2 * (before + after) / scale, 2 * before / scale)
    K = h.size + 1
    return [sp.csr_matrix(sp.diags(list(c), [0, -1, -2], shape=(K + 2, K))) for c in (slope, curvature)]


class CD(Transcription):
    """Central-difference formulation with fictitious end nodes."""

    name = "cd"
    order = 2
    #: the base class's pi / 2 (four grid points per period), inside CD's stability limit omega h < 2
    resolution_limit = np.pi / 2

    def declare(self):
        self.layout.add("q", self.n, self.nodes + 2)
        self.force_block(self.nodes)
        first_order.declare(self)
        self.differences = difference_stencils(self.h)

    def node_values(self, z, p):
        Q = self.layout.view(z, "q")
        qd, qdd = (self.time_scaled(xp.matmul_right(Q, D), z, -d) for d, D in enumerate(self.differences, 1))
        return Q[:, 1:-1], qd, qdd, self.forces(z)

    def defects(self, z, p):
        q, qd, qdd, u = self.node_values(z, p)
        eom = self.equations_of_motion(self.times(z), q, qd, qdd, u, p, x=first_order.states(self, z))
        return [eom] + first_order.trapezoidal(self, z, p, (q, qd, qdd, u))

    def trajectory_variables(self, trajectory):
        """The nodal q, extended to the fictitious nodes by Taylor expansion."""
        values = super().trajectory_variables(trajectory)
        q, qd, qdd = values["q"], values["qd"], values["qdd"]
        first, last = self.h[0], self.h[-1]
        before = q[:, :1] - first * qd[:, :1] + first**2 / 2 * qdd[:, :1]
        after = q[:, -1:] + last * qd[:, -1:] + last**2 / 2 * qdd[:, -1:]
        values["q"] = np.hstack([before, q, after])
        return values

    def interpolant(self, z):
        return cubic_hermite(self.t, *self.numeric_node_values(z))
