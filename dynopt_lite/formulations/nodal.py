"""The problem's functions of given nodal values: the G of the conventional formulation's design
sensitivity analysis (Wang & Arora, Section 4.2: psi = G(y_0..y_N, b)).

A Transcription whose variables are the nodal values themselves, w = (q, qd, qdd, u, b, beta), with no
defects: its ``evaluate(w)`` is the cost and constraints of the problem at those nodal values, so
their partial derivatives G_q, G_qd, G_qdd, G_b are a Jacobian of it (the same shared machinery of
:class:`~dynopt_lite.formulations.base.Transcription` as every formulation: boundary conditions,
design and point-wise constraints, the min-max bound and the cost). The problem it gets is the
conventional formulation's without the initial-state group (the integration imposes it).

Layout of w (blocks, each flattened column by column): q (n, K) | qd (n, K) | qdd (n, K) |
u (nu, K, with ``forces=True`` and a model with forces) | design (nb) | peak (1, with a peak cost).
Forces: the block u (their partials G_u give the gradients in the control values), or with
``forces=False`` fixed at ``problem.force_start``.
"""

from __future__ import annotations

import numpy as np

from .. import xp
from .base import Transcription


class NodalFunctions(Transcription):
    """The functions of the nodal values w (see the module docstring)."""

    name = "conventional"
    order = 2

    def __init__(self, problem, nodes, forces: bool = False):
        self.variable_forces = bool(forces) and problem.model.nu > 0
        super().__init__(problem, nodes)

    def declare(self):
        for name in ("q", "qd", "qdd"):
            self.layout.add(name, self.n, self.nodes)
        if self.variable_forces:
            self.layout.add("u", self.nu, self.nodes)

    def fixed_forces(self):
        """The forces at the nodes, (nu, K), held at ``problem.force_start`` (None without forces)."""
        return np.tile(self.problem.force_start[:, None], (1, self.nodes)) if self.nu else None

    def node_values(self, w, p):
        q = self.layout.view(w, "q")
        if self.variable_forces:
            return q, self.layout.view(w, "qd"), self.layout.view(w, "qdd"), self.layout.view(w, "u")
        u = self.fixed_forces()
        return (q, self.layout.view(w, "qd"), self.layout.view(w, "qdd"), xp.constant(u, q) if u is not None else None)

    def defects(self, w, p):
        return []
