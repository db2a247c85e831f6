"""HS: Hermite-Simpson collocation of the first-order equations, separated form (Section 5.2).

With x = (q, qd), f = (qd, qdd), nodes k = 0..N and midpoints m = k + 1/2 as variables, on
intervals of width h_k = t_{k+1} - t_k:

    x_m     - (x_k + x_{k+1}) / 2 - h_k/8 (f_k - f_{k+1})   = 0     (Hermite interpolation)
    x_{k+1} -  x_k - h_k/6 (f_k + 4 f_m + f_{k+1})          = 0     (Simpson quadrature)

qdd at nodes and midpoints comes from forward dynamics (``accelerations="eliminated"``) or is a
variable with the residual R = 0 imposed there (``accelerations="variables"``). Forces are variables
at nodes and midpoints (piecewise quadratic). Fourth order in q at the nodes. Integral costs use
Simpson's rule with the midpoints, so they stay fourth order too. Each interval is one step of a
one-step method (the midpoint is the interval's own), so on a non-uniform grid the order stays four in
the widest interval, max h_k (tests/formulations/test_grids.py observes it on graded grids).
First-order states x' = g of the model: the same Hermite-Simpson rule with midpoint values x_m as
variables (:func:`.first_order.hermite_simpson`), fourth order too.

Decision vector (blocks): q, qd (n, N+1) | q_mid, qd_mid (n, N) | [qdd (n, N+1), qdd_mid (n, N)]
    | u (nu, N+1) | u_mid (nu, N) | [x (nx, N+1), x_mid (nx, N)]
Constraints: midpoint_q, midpoint_qd, simpson_q, simpson_qd (n N each) | [eom (n(N+1)), eom_mid (n N)]
    | [state_midpoint, state_simpson (nx N each)]
Interpolant: q, qd cubic on each interval (the Hermite-Simpson polynomial), qdd and u quadratic.
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..problem import Response
from ..validation import check_choice
from . import first_order
from .base import Transcription
from .interpolation import hermite_simpson


class HS(Transcription):
    """Hermite-Simpson collocation (first-order form, separated)."""

    name = "hs"
    order = 4
    #: two collocation points per interval (node and midpoint): four per period at omega h = pi
    resolution_limit = np.pi
    state_rule = "hermite-simpson"

    def __init__(self, problem, nodes, accelerations: str = "eliminated"):
        self.accelerations = check_choice("accelerations", accelerations, ("eliminated", "variables"))
        super().__init__(problem, nodes)

    def declare(self):
        n, K = self.n, self.nodes
        self.t_mid = (self.t[:-1] + self.t[1:]) / 2
        self.layout.add("q", n, K)
        self.layout.add("qd", n, K)
        self.layout.add("q_mid", n, K - 1)
        self.layout.add("qd_mid", n, K - 1)
        if self.accelerations == "variables":
            self.layout.add("qdd", n, K)
            self.layout.add("qdd_mid", n, K - 1)
        self.force_block(K)
        self.force_block(K - 1, "u_mid")
        first_order.declare(self, midpoints=True)

    def _values(self, z, p, where: str):
        suffix = "" if where == "node" else "_mid"
        t = self.times(z, self.t if where == "node" else self.t_mid)
        q, qd = self.layout.view(z, "q" + suffix), self.layout.view(z, "qd" + suffix)
        u = self.forces(z, "u" + suffix)
        if self.accelerations == "variables":
            qdd = self.layout.view(z, "qdd" + suffix)
        else:
            qdd = self.model.solve_accelerations(t, q, qd, u, p, first_order.states(self, z, "x" + suffix))
        return t, q, qd, qdd, u

    def node_values(self, z, p):
        return self._values(z, p, "node")[1:]

    def defects(self, z, p):
        t, q, qd, qdd, u = self._values(z, p, "node")
        t_m, q_m, qd_m, qdd_m, u_m = self._values(z, p, "mid")
        eighth, sixth = self.h / 8, self.h / 6
        # velocities and accelerations with a free horizon's ratio (the base class's docstring)
        v, v_m = self.time_scaled(qd, z), self.time_scaled(qd_m, z)
        a, a_m = self.time_scaled(qdd, z, 2), self.time_scaled(qdd_m, z, 2)
        scaled = xp.scale_columns
        times = np.repeat(self.t[1:], self.n)
        out = [
            (
                "midpoint_q",
                xp.flatten(q_m - (q[:, :-1] + q[:, 1:]) / 2 - scaled(v[:, :-1] - v[:, 1:], eighth)),
                times,
            ),
            (
                "midpoint_qd",
                xp.flatten(v_m - (v[:, :-1] + v[:, 1:]) / 2 - scaled(a[:, :-1] - a[:, 1:], eighth)),
                times,
            ),
            (
                "simpson_q",
                xp.flatten(q[:, 1:] - q[:, :-1] - scaled(v[:, :-1] + 4 * v_m + v[:, 1:], sixth)),
                times,
            ),
            (
                "simpson_qd",
                xp.flatten(v[:, 1:] - v[:, :-1] - scaled(a[:, :-1] + 4 * a_m + a[:, 1:], sixth)),
                times,
            ),
        ]
        x, x_m = first_order.states(self, z), first_order.states(self, z, "x_mid")
        if self.accelerations == "variables":
            out.append(self.equations_of_motion(t, q, qd, qdd, u, p, x=x))
            out.append(self.equations_of_motion(t_m, q_m, qd_m, qdd_m, u_m, p, "eom_mid", x=x_m))
        return out + first_order.hermite_simpson(self, z, p, (q, qd, qdd, u), (t_m, q_m, qd_m, u_m))

    def integral_terms(self, z, p, fn):
        """Simpson's rule with the midpoints: h_k/6 (L_k + 4 L_m + L_{k+1}) on every interval."""
        t, q, qd, qdd, u = self._values(z, p, "node")
        t_m, q_m, qd_m, qdd_m, u_m = self._values(z, p, "mid")
        at_nodes = fn(Response(t, q, qd, qdd, u, p, first_order.states(self, z)))
        at_mids = fn(Response(t_m, q_m, qd_m, qdd_m, u_m, p, first_order.states(self, z, "x_mid")))
        w_nodes = self.trapezoid_weights() / 3
        w_mids = 4 * self.h / 6
        terms = xp.concat(
            [xp.flatten(at_nodes * xp.constant(w_nodes, at_nodes)), xp.flatten(xp.scale_columns(at_mids, w_mids))]
        )
        return self.time_scaled(terms, z)

    def trajectory_variables(self, trajectory):
        """The node blocks (see the base class) and the midpoint blocks ``*_mid``."""
        values = super().trajectory_variables(trajectory)
        values.update(zip(("q_mid", "qd_mid", "qdd_mid", "u_mid"), trajectory(self.t_mid)))
        return values

    def interpolant(self, z):
        p = self.design_values(z)
        node = [np.asarray(v) if v is not None else None for v in self._values(z, p, "node")[1:]]
        mid = [np.asarray(v) if v is not None else None for v in self._values(z, p, "mid")[1:]]
        return hermite_simpson(self.t, node, mid)
