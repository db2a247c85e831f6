"""The scaled NLP as the SQP sees it: compiled functions, bounds and the KKT matrix's sparsity.

Over the scaled NLP of :mod:`dynopt_lite.nlp` (``y``: n scaled variables, ``g``: m scaled rows),

    minimize f(y)   subject to   lbg <= g(y) <= ubg,   lby <= y <= uby,

CasADi compiles, from the same traced formulation code that IPOPT gets, the values (f, g), the first
derivatives (gradient c = grad f, sparse Jacobian A = dg/dy) and the regularized Hessian of the
Lagrangian hess_yy (f + lam_g' g) + delta I (step 1 of the SQP).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .kkt import KKTPattern


class ScaledNLP:
    """The compiled functions of one scaled NLP (values, first derivatives, the regularized Hessian of
    step 2) and the sparsity of the KKT matrix of step 2."""

    def __init__(self, nlp):
        y, f, g = nlp.casadi_problem()
        has_parameters = len(nlp.parameter_names) > 0
        p = nlp.parameter_symbols() if has_parameters else ca.SX.sym("p", 0)
        self.n, self.m = y.numel(), g.numel()
        lam = ca.SX.sym("lam", self.m)
        delta = ca.SX.sym("delta")
        lby, uby, lbg, ubg = nlp.scaled_bounds()
        self.equality = np.flatnonzero(lbg == ubg)
        self.inequality = np.flatnonzero(lbg != ubg)
        self.params = nlp.parameter_values() if has_parameters else np.zeros(0)
        jac = ca.jacobian(g, y)
        # the QP's Hessian H + delta I (steps 2 and 3)
        hess = ca.hessian(f + ca.dot(lam, g), y)[0] + delta * ca.SX.eye(self.n)
        self.values = ca.Function("values", [y, p], [f, g])
        self.first = ca.Function("first", [y, p], [f, g, ca.gradient(f, y), jac])
        self.hessian = ca.Function("hessian", [y, p, lam, delta], [hess])
        self.hess_sparsity, self.jac_sparsity = hess.sparsity(), jac.sparsity()
        self.kkt_pattern = KKTPattern(self.hess_sparsity, self.jac_sparsity, self.m)
        self.kkt_sparsity = self.kkt_pattern.sparsity
        self.bounds = lby, uby, lbg, ubg

    def update(self, nlp) -> None:
        """Take the parameter values and bounds of ``nlp``, a rebinding of the NLP these functions were
        compiled from (:meth:`dynopt_lite.nlp.NLP.rebind`: same structure, new numbers)."""
        lby, uby, lbg, ubg = nlp.scaled_bounds()
        if lby.size != self.n or lbg.size != self.m or not np.array_equal(np.flatnonzero(lbg == ubg), self.equality):
            raise ValueError(
                "the NLP given to the SQP must have the variables and equality rows of the one it was built for"
            )
        if len(nlp.parameter_names):
            self.params = nlp.parameter_values()
        self.bounds = lby, uby, lbg, ubg

    def kkt(self, H, A, D, diagonal=None) -> ca.DM:
        """The KKT matrix [[H + diag(diagonal), A'], [A, -diag(D)]] with :attr:`kkt_sparsity`."""
        return self.kkt_pattern.assemble(H, A, D, diagonal)

    def violation(self, g):
        """Constraint violation v_i of every row of g (zero where the bounds hold)."""
        _, _, lbg, ubg = self.bounds
        return np.maximum(np.maximum(lbg - g, g - ubg), 0.0)
