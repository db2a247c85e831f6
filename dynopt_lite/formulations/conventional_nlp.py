"""The conventional formulation's NLP as the solvers see it, and its derivative engine.

:class:`ConventionalNLP` offers the interface of :class:`dynopt_lite.nlp.NLP` over
:class:`~dynopt_lite.formulations.conventional.Conventional`: variables z = (b, beta) = s_z * y, scaled
by :func:`dynopt_lite.nlp.choose_scaling` with the design sensitivity gradients at the start. Its
derivative engine on the SciPy path is :class:`DesignSensitivity` (values by one Newmark integration,
first derivatives by direct differentiation or the adjoint method; no exact Hessian:
``exact_hessian = False``), beside the compiled and complex-step engines of the simultaneous
formulations (:data:`dynopt_lite.nlp.DERIVATIVES`); on the CasADi path :meth:`ConventionalNLP.casadi_problem`
builds the Newmark recursion symbolically (SX, or MX with forces or a free initial state:
:attr:`~dynopt_lite.formulations.conventional.Conventional.symbol_type`). The model parameters are
fixed numbers here: no NLP parameters.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..nlp import choose_scaling
from .time_stepping import NewmarkConvergenceError


class ConventionalNLP:
    """The nested problem as the solvers see it (see the module docstring).

    Parameters
    ----------
    conventional : Conventional
    z0 : array (nz,)
        Starting point (unscaled), clipped to the bounds.
    scaling : bool
    """

    exact_hessian = False
    parameter_names = ()
    n_f = 1

    def __init__(self, conventional, z0, scaling: bool = True):
        conv = self.transcription = conventional
        self.layout, self.n_z, self.n_g = conv.layout, conv.nz, conv.n_g
        self.lbz, self.ubz, self.lbg, self.ubg = conv.lbz, conv.ubz, conv.lbg, conv.ubg
        self.z0 = np.clip(np.asarray(z0, dtype=float), self.lbz, self.ubz)
        self.method = conv.choose_method(conv.gradient)
        self.scaling = bool(scaling)
        self.s_z, self.s_g, self.s_f = np.ones(self.n_z), np.ones(self.n_g), 1.0
        if self.scaling:
            # the design by its starting magnitudes: the SciPy path's solvers here are quasi-Newton
            # (SLSQP, BFGS), whose first Hessian is the identity in the scaled variables; scaled by
            # its bounds, a unit step is many times the design and SLSQP's path is decided by round-off
            try:
                self.s_z, self.s_g, self.s_f = choose_scaling(
                    self.layout.blocks.values(),
                    self.z0,
                    lambda z: conv.gradients(z, self.method)[2:],
                    by_start=("design",),
                )
            except NewmarkConvergenceError as err:
                raise NewmarkConvergenceError(
                    f"conventional: the starting point does not simulate ({conv.shooting_diagnosis(self.z0)}): {err}"
                ) from None
        self._engine = None

    @property
    def jacobian_nonzeros(self) -> int:
        """Entries of the dense constraint Jacobian dg/dz."""
        return self.n_g * self.n_z

    def constraint_jacobian_pattern(self) -> sp.csr_matrix:
        return self.transcription.jacobian_structure()[0]

    def scaled_bounds(self):
        return (self.lbz / self.s_z, self.ubz / self.s_z, self.lbg * self.s_g, self.ubg * self.s_g)

    def to_scaled(self, z):
        return np.asarray(z, dtype=float) / self.s_z

    def from_scaled(self, y):
        """z at the scaled point y, clipped to the bounds (the nested functions are defined on the
        design box only, e.g. positive masses)."""
        return np.clip(np.asarray(y, dtype=float) * self.s_z, self.lbz, self.ubz)

    def evaluate(self, z):
        """Unscaled (cost, g) at z by one Newmark integration."""
        try:
            return self.transcription.values(z)
        except NewmarkConvergenceError as err:
            raise NewmarkConvergenceError(f"conventional: the point does not simulate: {err}") from None

    # -- CasADi path ------------------------------------------------------------------------------
    def casadi_problem(self):
        """Symbolic scaled problem (y, f, g): the Newmark recursion in CasADi SX or MX."""
        conv = self.transcription
        steps = conv.newton_steps()
        conv.path_stats = {"newton_steps": steps}
        y = conv.symbol_type.sym("y", self.n_z)
        f, g = conv.symbolic(y * ca.DM(self.s_z), steps)
        return y, self.s_f * f, g * ca.DM(self.s_g)

    def parameter_symbols(self):
        return ca.SX.sym("p", 0)

    def parameter_values(self) -> np.ndarray:
        return np.zeros(0)

    # -- SciPy path ------------------------------------------------------------------------------------
    def numeric(self, derivatives: str | None = None) -> DesignSensitivity:
        """The SciPy path's evaluation in scaled variables: the :class:`DesignSensitivity` engine
        (formulation option ``gradient``). The engines of the simultaneous formulations
        (``derivatives``) do not apply: naming one is an error."""
        if derivatives is not None:
            raise ValueError(
                f"solver option derivatives={derivatives!r} does not apply to the conventional "
                "formulation: its gradients come from design sensitivity analysis; choose it with "
                "formulation_options={'gradient': 'direct' | 'adjoint' | 'auto'}"
            )
        self.transcription.path_stats = {"gradient": self.method}
        if self._engine is None:
            self._engine = DesignSensitivity(self)
        return self._engine


class DesignSensitivity:
    """The derivative engine of the conventional formulation, in scaled variables y: ``cost``,
    ``constraints`` (one Newmark integration, cached by the formulation), ``cost_gradient`` and
    ``constraint_jacobian`` (dense, by the design sensitivity analysis ``nlp.method``: "direct" or
    "adjoint")."""

    def __init__(self, nlp: ConventionalNLP):
        self.nlp = nlp

    def cost(self, y):
        nlp = self.nlp
        return nlp.s_f * nlp.transcription.values(y * nlp.s_z)[0]

    def constraints(self, y):
        nlp = self.nlp
        return nlp.transcription.values(y * nlp.s_z)[1] * nlp.s_g

    def cost_gradient(self, y):
        nlp = self.nlp
        return nlp.s_f * nlp.transcription.gradients(y * nlp.s_z, nlp.method)[2] * nlp.s_z

    def constraint_jacobian(self, y):
        nlp = self.nlp
        dg = nlp.transcription.gradients(y * nlp.s_z, nlp.method)[3]
        return sp.csr_matrix(dg * nlp.s_g[:, None] * nlp.s_z)
