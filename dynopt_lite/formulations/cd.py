"""CD: central differences applied directly to the second-order equations (Section 6.1).

Nodal displacements are the only trajectory variables, with one fictitious node before t_0 and one
after t_N, so that every grid point j = 0..N has the second-order central differences

    qd_j  = (q_{j+1} - q_{j-1}) / (2 h)
    qdd_j = (q_{j+1} - 2 q_j + q_{j-1}) / h^2

and the equations of motion R(t_j, q_j, qd_j, qdd_j, u_j) = 0 are imposed at all N + 1 grid points
(t_0 included). Velocities at the ends use the fictitious nodes, so the method stays second order
throughout; with the 2n initial conditions the system is square in simulation mode. First-order
states x' = g of the model: the trapezoidal rule x_{k+1} - x_k - h_k/2 (g_k + g_{k+1}) = 0 at the grid
points (:func:`.first_order.trapezoidal`), second order like the central differences.

Decision vector (blocks): q (n, N+3) at t_{-1}, t_0, ..., t_N, t_{N+1} | u (nu, N+1) | [x (nx, N+1)]
Constraints: eom (n (N+1)) | [state_trapezoid (nx N)]
Interpolant: cubic Hermite through (q_j, qd_j); qdd and u piecewise linear.
"""

from __future__ import annotations

import numpy as np

from . import first_order
from .base import Transcription
from .interpolation import cubic_hermite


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

    def node_values(self, z, p):
        Q, h = self.layout.view(z, "q"), self.h
        q = Q[:, 1:-1]
        qd = (Q[:, 2:] - Q[:, :-2]) / (2 * h)
        qdd = (Q[:, 2:] - 2 * Q[:, 1:-1] + Q[:, :-2]) / h**2
        return q, qd, qdd, self.forces(z)

    def defects(self, z, p):
        q, qd, qdd, u = self.node_values(z, p)
        eom = self.equations_of_motion(self.t, q, qd, qdd, u, p, x=first_order.states(self, z))
        return [eom] + first_order.trapezoidal(self, z, p, (q, qd, qdd, u))

    def trajectory_variables(self, trajectory):
        """The nodal q, extended to the fictitious nodes by Taylor expansion."""
        values = super().trajectory_variables(trajectory)
        q, qd, qdd, h = values["q"], values["qd"], values["qdd"], self.h
        before = q[:, :1] - h * qd[:, :1] + h**2 / 2 * qdd[:, :1]
        after = q[:, -1:] + h * qd[:, -1:] + h**2 / 2 * qdd[:, -1:]
        values["q"] = np.hstack([before, q, after])
        return values

    def interpolant(self, z):
        return cubic_hermite(self.t, *self.numeric_node_values(z))
