"""Newmark: the Newmark relations as constraints on nodal q, qd, qdd (Wang & Arora, Section 6.2).

Variables at every grid point j = 0..N: displacements, velocities and accelerations. Constraints,
with the step h_k = t_{k+1} - t_k of each interval:

    R(t_j, q_j, qd_j, qdd_j, u_j) = 0                                                  (j = 0..N)
    q_{k+1}  - q_k  - h_k qd_k - h_k^2/2 ((1 - 2 beta) qdd_k + 2 beta qdd_{k+1}) = 0     (k = 0..N-1)
    qd_{k+1} - qd_k - h_k ((1 - gamma) qdd_k + gamma qdd_{k+1}) = 0

beta = 1/4, gamma = 1/2 (average acceleration, the default) is unconditionally stable and second order;
it is exactly trapezoidal collocation with accelerations as variables (a test shows it). Other choices
(gamma != 1/2) are first order. Newmark's method is one-step, so with variable steps these orders
hold in the largest step, max h_k (tests/formulations/test_grids.py observes them on graded grids).
First-order states x' = g of the model: the trapezoidal rule x_{k+1} - x_k - h_k/2 (g_k + g_{k+1}) = 0
(:func:`.first_order.trapezoidal`), second order like the average-acceleration method.

Decision vector (blocks): q (n, N+1) | qd (n, N+1) | qdd (n, N+1) | u (nu, N+1) | [x (nx, N+1)]
Constraints: eom (n (N+1)) | newmark_q (n N) | newmark_qd (n N) | [state_trapezoid (nx N)]
Interpolant: qdd and u piecewise linear, qd quadratic, q cubic (exact for average acceleration).
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..validation import check_finite_scalar
from . import first_order
from .base import Transcription
from .interpolation import piecewise_polynomial_from_nodes


def newmark_relations(q, qd, qdd, h, beta: float, gamma: float):
    """Residuals of the Newmark displacement and velocity updates on every interval.

    Blocks (n, N+1) in, blocks (n, N) out; ``h`` the step of every interval (N,), or one step for
    all, s. Shared with the conventional formulation, whose time stepping solves these same
    relations one interval at a time.
    """
    a0, a1 = qdd[:, :-1], qdd[:, 1:]
    h = np.asarray(h, dtype=float)
    scaled = xp.scale_columns
    r_q = q[:, 1:] - q[:, :-1] - scaled(qd[:, :-1], h) - scaled((1 - 2 * beta) * a0 + 2 * beta * a1, h**2 / 2)
    r_qd = qd[:, 1:] - qd[:, :-1] - scaled((1 - gamma) * a0 + gamma * a1, h)
    return r_q, r_qd


class Newmark(Transcription):
    """Newmark's method with nodal q, qd, qdd as variables."""

    name = "newmark"
    order = 2

    def __init__(self, problem, nodes, beta: float = 0.25, gamma: float = 0.5):
        self.beta = check_finite_scalar("beta (Newmark)", beta, nonnegative=True)
        self.gamma = check_finite_scalar("gamma (Newmark)", gamma, nonnegative=True)
        if self.beta > 0.5 or self.gamma > 1.0:
            raise ValueError(
                f"Newmark parameters must satisfy 0 <= beta <= 1/2 and 0 <= gamma <= 1; "
                f"got beta = {beta}, gamma = {gamma}"
            )
        super().__init__(problem, nodes)

    def declare(self):
        for name in ("q", "qd", "qdd"):
            self.layout.add(name, self.n, self.nodes)
        self.force_block(self.nodes)
        first_order.declare(self)

    def node_values(self, z, p):
        view = self.layout.view
        return view(z, "q"), view(z, "qd"), view(z, "qdd"), self.forces(z)

    def defects(self, z, p):
        q, qd, qdd, u = self.node_values(z, p)
        # with a free horizon the relations on the reference widths hold for r qd and r^2 qdd (base class)
        v, a = self.time_scaled(qd, z), self.time_scaled(qdd, z, 2)
        r_q, r_qd = newmark_relations(q, v, a, self.h, self.beta, self.gamma)
        steps = np.repeat(self.t[1:], self.n)
        return [
            self.equations_of_motion(self.times(z), q, qd, qdd, u, p, x=first_order.states(self, z)),
            ("newmark_q", xp.flatten(r_q), steps),
            ("newmark_qd", xp.flatten(r_qd), steps),
        ] + first_order.trapezoidal(self, z, p, (q, qd, qdd, u))

    def interpolant(self, z):
        return piecewise_polynomial_from_nodes(self.t, *self.numeric_node_values(z))
