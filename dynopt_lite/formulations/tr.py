"""TR: trapezoidal collocation of the first-order equations (Wang & Arora, Section 5.1).

With x = (q, qd) and xd = f(t, x, u) = (qd, qdd(t, q, qd, u)), on intervals k = 0..N-1 of width
h_k = t_{k+1} - t_k:

    q_{k+1}  - q_k  - h_k/2 (qd_k  + qd_{k+1})  = 0
    qd_{k+1} - qd_k - h_k/2 (qdd_k + qdd_{k+1}) = 0

where qdd_k either comes from forward dynamics of the model residual (``accelerations="eliminated"``,
the textbook first-order form) or is a variable with the residual R(t_k, q_k, qd_k, qdd_k, u_k) = 0
imposed at every node (``accelerations="variables"``). The second variant is exactly Newmark's
average-acceleration method (beta = 1/4, gamma = 1/2); both give the same solution. Second order.
The rule is one-step, so on a non-uniform grid it stays second order in the widest interval, max h_k
(tests/formulations/test_grids.py observes it on graded grids). First-order states
x' = g of the model: the same trapezoidal rule, x_{k+1} - x_k - h_k/2 (g_k + g_{k+1}) = 0
(:func:`.first_order.trapezoidal`), so they stay second order too.

Decision vector (blocks): q (n, N+1) | qd (n, N+1) | [qdd (n, N+1)] | u (nu, N+1) | [x (nx, N+1)]
Constraints: defect_q (n N) | defect_qd (n N) | [eom (n (N+1))] | [state_trapezoid (nx N)]
Interpolant: qdd and u piecewise linear, qd piecewise quadratic, q piecewise cubic (each the
integral of the one below, matching the nodes exactly).
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..validation import check_choice
from . import first_order
from .base import Transcription
from .interpolation import piecewise_polynomial_from_nodes


class TR(Transcription):
    """Trapezoidal collocation (first-order form)."""

    name = "tr"
    order = 2

    def __init__(self, problem, nodes, accelerations: str = "eliminated"):
        self.accelerations = check_choice("accelerations", accelerations, ("eliminated", "variables"))
        super().__init__(problem, nodes)

    def declare(self):
        n, K = self.n, self.nodes
        self.layout.add("q", n, K)
        self.layout.add("qd", n, K)
        if self.accelerations == "variables":
            self.layout.add("qdd", n, K)
        self.force_block(K)
        first_order.declare(self)

    def node_values(self, z, p):
        q, qd, u = self.layout.view(z, "q"), self.layout.view(z, "qd"), self.forces(z)
        if self.accelerations == "variables":
            qdd = self.layout.view(z, "qdd")
        else:
            qdd = self.model.solve_accelerations(self.times(z), q, qd, u, p, first_order.states(self, z))
        return q, qd, qdd, u

    def defects(self, z, p):
        q, qd, qdd, u = self.node_values(z, p)
        half, times = self.h / 2, np.repeat(self.t[1:], self.n)
        v, a = self.time_scaled(qd, z), self.time_scaled(qdd, z, 2)  # qd, qdd with a free horizon's ratio
        out = [
            ("defect_q", xp.flatten(q[:, 1:] - q[:, :-1] - xp.scale_columns(v[:, :-1] + v[:, 1:], half)), times),
            ("defect_qd", xp.flatten(v[:, 1:] - v[:, :-1] - xp.scale_columns(a[:, :-1] + a[:, 1:], half)), times),
        ]
        if self.accelerations == "variables":
            out.append(self.equations_of_motion(self.times(z), q, qd, qdd, u, p, x=first_order.states(self, z)))
        return out + first_order.trapezoidal(self, z, p, (q, qd, qdd, u))

    def interpolant(self, z):
        return piecewise_polynomial_from_nodes(self.t, *self.numeric_node_values(z))
