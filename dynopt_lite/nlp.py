"""The NLP handed to a solver: a Transcription with scaling, traced once with CasADi.

    minimize    s_f * sum(cost_terms(z))
    subject to  lbg <= g(z) <= ubg  (scaled row by row by s_g),  lbz <= z <= ubz,  z = s_z * y

The solvers work in the scaled variables y. Scaling (``scaling=True``, the default) is automatic and
follows one rule, :func:`choose_scaling`, shared by every formulation (the conventional one included):
* variables: per block, the largest finite bound magnitude when both bounds are finite, otherwise
  the largest magnitude of the block in the starting point (1 when that is zero); a block the NLP
  names in ``by_start`` (the conventional formulation's design, solved by quasi-Newton methods, and a
  free horizon's T) is scaled entry by entry by its starting magnitude instead. There is no floor
  relative to other blocks: a block's scale comes from that block alone, so blocks of very different
  magnitudes (displacements in m, stiffnesses in N/m) each get their own;
* constraints: each row divided by the largest entry of its row of the scaled Jacobian at the start;
* cost: divided by the largest entry of its scaled gradient when that exceeds 1.
``scaling=False`` leaves everything at 1: a test and lesson 08a show the difference it makes.

Every NLP-like object a backend accepts offers the interface of :class:`NLP`: ``n_z``, ``n_g``,
bounds, ``s_z``/``s_g``/``s_f``, :meth:`~NLP.scaled_bounds`, :meth:`~NLP.to_scaled`/:meth:`~NLP.from_scaled`,
:meth:`~NLP.casadi_problem` (CasADi path), :meth:`~NLP.numeric` (SciPy path: cost, constraints and their
derivatives in scaled variables), ``exact_hessian`` (False: the SciPy path uses quasi-Newton
updates), the NLP parameters and :meth:`~NLP.evaluate`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .derivatives import CompiledSparse, ComplexStepJacobian, LagrangianHessian
from .validation import check_choice


class NLP:
    """A scaled NLP over a simultaneous formulation.

    Parameters
    ----------
    transcription : Transcription
    z0 : array
        Starting point (unscaled).
    scaling : bool
    """

    #: exact Lagrangian Hessians are available (the SciPy path's trust-constr uses them)
    exact_hessian = True

    def __init__(self, transcription, z0, scaling: bool = True, parameters=()):
        self.transcription = transcription
        model_parameters = transcription.problem.model.parameters
        design_names = set(transcription.problem.design_names)
        for name in parameters:
            if name not in model_parameters or name in design_names:
                raise ValueError(
                    f"NLP parameter {name!r} must be a model parameter that is not a design "
                    f"variable; allowed: {', '.join(k for k in model_parameters if k not in design_names)}"
                )
        self.parameter_names = tuple(parameters)
        self.layout = transcription.layout
        self.n_z = self.layout.size
        self.lbz, self.ubz = self.layout.lower(), self.layout.upper()
        self.lbg, self.ubg = transcription.constraint_bounds()
        self.n_g = self.lbg.size
        self.z0 = np.clip(np.asarray(z0, dtype=float), self.lbz, self.ubz)
        self._trace()
        self.scaling = bool(scaling)
        self.s_z, self.s_g, self.s_f = np.ones(self.n_z), np.ones(self.n_g), 1.0
        self._numeric = None
        if self.scaling:
            self._choose_scaling()

    # -- tracing ---------------------------------------------------------------------------
    def _trace(self):
        z = ca.SX.sym("z", self.n_z)
        self._p_sym = ca.SX.sym("p", len(self.parameter_names))
        self.transcription.symbolic_parameters = {name: self._p_sym[i] for i, name in enumerate(self.parameter_names)}
        try:
            cost_terms, g = self.transcription.evaluate(z)
        finally:
            self.transcription.symbolic_parameters = None
        self.n_f = cost_terms.numel()
        self._z_sym, self._f_terms_sym, self._g_sym = z, cost_terms, g
        # the derivatives' structure, and their symbols for the SciPy path's compiled engine
        # (NumericNLP, derivatives="compiled"): weights w of the stacked [cost terms; g], Lagrangian w . F
        stacked = ca.vertcat(cost_terms, g)
        jacobian = ca.jacobian(stacked, z)
        weights = ca.SX.sym("w", stacked.numel())
        hessian = ca.hessian(ca.dot(weights, stacked), z)[0]
        self._derivative_symbols = {"jacobian": jacobian, "weights": weights, "hessian": hessian}
        self.jac_pattern = _to_scipy(jacobian.sparsity())
        self.hess_pattern = _to_scipy(hessian.sparsity())
        self.cost_is_linear = ca.hessian(ca.sum1(cost_terms), z)[0].nnz() == 0

    @property
    def jacobian_nonzeros(self) -> int:
        """Nonzeros of the constraint Jacobian dg/dz."""
        return int(self.jac_pattern[self.n_f :].nnz)

    def constraint_jacobian_pattern(self) -> sp.csr_matrix:
        return sp.csr_matrix(self.jac_pattern[self.n_f :])

    # -- scaling -----------------------------------------------------------------------------
    def _choose_scaling(self):
        def derivatives(z):
            J = sp.csr_matrix(self.numeric().jacobian_unscaled(z))
            return np.asarray(J[: self.n_f].sum(axis=0)).ravel(), J[self.n_f :]

        # a free horizon's T by its start (its typical value: bounds may be loose, e.g. 0.1 to 100 s)
        self.s_z, self.s_g, self.s_f = choose_scaling(
            self.layout.blocks.values(), self.z0, derivatives, by_start=("horizon",)
        )

    # -- scaled problem data ---------------------------------------------------------------
    def scaled_bounds(self):
        return (self.lbz / self.s_z, self.ubz / self.s_z, self.lbg * self.s_g, self.ubg * self.s_g)

    def to_scaled(self, z):
        return np.asarray(z, dtype=float) / self.s_z

    def from_scaled(self, y):
        return np.asarray(y, dtype=float) * self.s_z

    def casadi_problem(self):
        """Symbolic scaled problem: (y, f, g) as CasADi SX."""
        y = ca.SX.sym("y", self.n_z)
        z_of_y = y * ca.DM(self.s_z)
        f = self.s_f * ca.sum1(ca.substitute(self._f_terms_sym, self._z_sym, z_of_y))
        g = ca.substitute(self._g_sym, self._z_sym, z_of_y) * ca.DM(self.s_g)
        return y, f, g

    def parameter_symbols(self):
        """The CasADi symbol of the NLP parameters (empty when there are none)."""
        return self._p_sym

    def parameter_values(self) -> np.ndarray:
        """Current values of the NLP parameters, read from the transcription's problem."""
        params = self.transcription.problem.model.parameters
        return np.array([params[name] for name in self.parameter_names], dtype=float)

    def rebind(self, transcription) -> NLP:
        """The same traced and scaled NLP for a problem of identical structure (other bounds or
        parameter values): no re-tracing. Used to re-solve from widgets."""
        if [(g.name, g.size) for g in transcription.groups] != [
            (g.name, g.size) for g in self.transcription.groups
        ] or transcription.layout.size != self.n_z:
            raise ValueError("rebind: the new problem's constraint groups or variables differ in structure")
        new = object.__new__(NLP)
        new.__dict__.update(self.__dict__)
        new.transcription = transcription
        new.lbz, new.ubz = transcription.layout.lower(), transcription.layout.upper()
        new.lbg, new.ubg = transcription.constraint_bounds()
        new._numeric = None
        return new

    def numeric(self, derivatives: str = "complex-step") -> NumericNLP:
        """The NumPy-facing evaluation of this NLP with derivative engine ``derivatives``
        (:data:`DERIVATIVES`; one instance per engine, kept)."""
        check_choice("derivatives", derivatives, DERIVATIVES)
        if self._numeric is None:
            self._numeric = {}
        if derivatives not in self._numeric:
            self._numeric[derivatives] = NumericNLP(self, derivatives)
        return self._numeric[derivatives]

    def evaluate(self, z):
        """Unscaled (cost, g) at z by NumPy (the SciPy path's evaluation)."""
        f_terms, g = self.transcription.evaluate(np.asarray(z))
        return float(np.real(np.sum(f_terms))), np.real(np.asarray(g))


#: derivative engines of the SciPy path (:mod:`dynopt_lite.derivatives`): CasADi functions compiled from
#: the traced symbols, or the readable NumPy engine (complex-step Jacobians, differenced gradients)
DERIVATIVES = ("compiled", "complex-step")


class NumericNLP:
    """Numeric evaluation of a scaled NLP with exact sparse derivatives (the SciPy path).

    Parameters
    ----------
    nlp : NLP
    derivatives : {"complex-step", "compiled"}
        ``"complex-step"``: values by NumPy evaluation of the formulation, Jacobians by coloured complex
        steps, Lagrangian Hessians by coloured differences of those gradients. ``"compiled"``: values,
        Jacobians and Lagrangian Hessians by CasADi functions of the symbols traced from the same
        formulation code (:class:`dynopt_lite.derivatives.CompiledSparse`), at the NLP parameters'
        current values. Both give the same numbers to round-off (the Hessian to the differences'
        truncation error).
    """

    def __init__(self, nlp: NLP, derivatives: str = "complex-step"):
        check_choice("derivatives", derivatives, DERIVATIVES)
        self.nlp, self.derivatives = nlp, derivatives
        self._n_f = n_f = nlp.n_f
        if derivatives == "complex-step":

            def stacked(z):
                f_terms, g = nlp.transcription.evaluate(z)
                return np.concatenate([np.ravel(f_terms), np.ravel(g)])

            self._stacked = stacked
            self.jacobian_unscaled = ComplexStepJacobian(stacked, nlp.jac_pattern)
            self.hessian_unscaled = LagrangianHessian(self.jacobian_unscaled, nlp.hess_pattern)
            return
        z, p = nlp._z_sym, nlp._p_sym
        symbols = nlp._derivative_symbols
        jacobian, weights = symbols["jacobian"], symbols["weights"]
        self._values = ca.Function("values", [z, p], [ca.sum1(nlp._f_terms_sym), nlp._g_sym])
        self._cost_gradient = ca.Function("cost_gradient", [z, p], [ca.densify(ca.sum1(jacobian[:n_f, :]))])
        self._stacked_jacobian = CompiledSparse("jacobian", [z, p], jacobian)
        self._constraint_jacobian = CompiledSparse("constraint_jacobian", [z, p], jacobian[n_f:, :])
        self._hessian = CompiledSparse("hessian", [z, p, weights], symbols["hessian"], symmetric=True)
        self._last_values = (None, None)
        self.jacobian_unscaled = self._compiled_jacobian_unscaled
        self.hessian_unscaled = self._compiled_hessian_unscaled

    # the compiled engine's unscaled derivatives of the stacked [cost terms; g], as jacobian_unscaled(z)
    # and hessian_unscaled(z, weights) (the complex-step engine's are the objects of its derivatives)
    def _compiled_jacobian_unscaled(self, z) -> sp.csr_matrix:
        return sp.csr_matrix(self._stacked_jacobian(np.asarray(z, dtype=float), self.nlp.parameter_values()))

    def _compiled_hessian_unscaled(self, z, weights) -> sp.csr_matrix:
        return sp.csr_matrix(
            self._hessian(np.asarray(z, dtype=float), self.nlp.parameter_values(), np.asarray(weights, dtype=float))
        )

    def _compiled_values(self, y):
        """(cost, g) unscaled at scaled y, kept for the last y (the solver asks cost and g at each point)."""
        key = np.asarray(y, dtype=float).tobytes()
        if self._last_values[0] != key:
            f, g = self._values(self.nlp.from_scaled(y), self.nlp.parameter_values())
            self._last_values = (key, (float(f), np.asarray(g, dtype=float).ravel()))
        return self._last_values[1]

    # scaled interface, y = z / s_z
    def cost(self, y):
        nlp = self.nlp
        if self.derivatives == "compiled":
            return float(nlp.s_f * self._compiled_values(y)[0])
        f_terms, _ = nlp.transcription.evaluate(nlp.from_scaled(y))
        return float(nlp.s_f * np.sum(f_terms))

    def constraints(self, y):
        nlp = self.nlp
        if self.derivatives == "compiled":
            return self._compiled_values(y)[1] * nlp.s_g
        _, g = nlp.transcription.evaluate(nlp.from_scaled(y))
        return np.asarray(g, dtype=float) * nlp.s_g

    def _jac(self, y):
        return self.jacobian_unscaled(self.nlp.from_scaled(y))

    def cost_gradient(self, y):
        nlp = self.nlp
        if self.derivatives == "compiled":
            gradient = np.asarray(self._cost_gradient(nlp.from_scaled(y), nlp.parameter_values()), dtype=float)
            return gradient.ravel() * nlp.s_z * nlp.s_f
        J = self._jac(y)
        return np.asarray(J[: self._n_f].sum(axis=0)).ravel() * nlp.s_z * nlp.s_f

    def constraint_jacobian(self, y):
        nlp = self.nlp
        if self.derivatives == "compiled":
            jac = self._constraint_jacobian
            data = jac.data(nlp.from_scaled(y), nlp.parameter_values())
            return sp.csr_matrix(jac.matrix(data * nlp.s_g[jac.rows] * nlp.s_z[jac.cols]))
        J = self._jac(y)[self._n_f :]
        return sp.csr_matrix(sp.diags(nlp.s_g) @ J @ sp.diags(nlp.s_z))

    def lagrangian_hessian(self, y, cost_weight, multipliers):
        """Hessian of cost_weight * f(y) + multipliers . g(y) in scaled variables."""
        nlp = self.nlp
        weights = np.concatenate([np.full(self._n_f, cost_weight * nlp.s_f), multipliers * nlp.s_g])
        if self.derivatives == "compiled":
            hess = self._hessian
            data = hess.data(nlp.from_scaled(y), nlp.parameter_values(), weights)
            return sp.csr_matrix(hess.matrix(data * (nlp.s_z[hess.rows] * nlp.s_z[hess.cols])))
        H = self.hessian_unscaled(nlp.from_scaled(y), weights)
        S = sp.diags(nlp.s_z)
        return sp.csr_matrix(S @ H @ S)


def choose_scaling(blocks, z0, derivatives, by_start=()) -> tuple[np.ndarray, np.ndarray, float]:
    """The one scaling rule of every NLP (see the module docstring): ``(s_z, s_g, s_f)``.

    Parameters
    ----------
    blocks : iterable of Block
        The decision vector's blocks (``slice``, ``size``, ``lower``, ``upper``).
    z0 : ndarray (n_z,)
        Starting point (unscaled).
    derivatives : callable z -> (cost gradient (n_z,), constraint Jacobian (n_g, n_z))
        Unscaled first derivatives (the Jacobian dense or sparse).
    by_start : iterable of str
        Blocks whose entries are scaled by their own magnitude in the starting point (where it is
        nonzero) instead of by their bounds: the typical-value scaling that quasi-Newton solvers need,
        whose first Hessian is the identity in the scaled variables, so that a unit step changes a
        variable by about its own size.
    """
    z0 = np.asarray(z0, dtype=float)
    s_z = np.ones(z0.size)
    by_start = set(by_start)
    for b in blocks:
        if not b.size:
            continue
        lo, hi = b.lower, b.upper
        if b.name in by_start:
            start = np.abs(z0[b.slice])
            s = np.where(start > 0, start, np.maximum(np.abs(lo), np.abs(hi)))
            s = np.where(np.isfinite(s), s, 1.0)
        elif np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
            s = np.maximum(np.abs(lo), np.abs(hi))
        else:
            block_max = np.max(np.abs(z0[b.slice]), initial=0.0)
            s = np.full(b.size, block_max if block_max > 0 else 1.0)  # nothing known: unit scale
        s_z[b.slice] = s
    s_z[s_z == 0] = 1.0
    cost_gradient, jacobian = derivatives(z0)
    J = sp.csr_matrix(jacobian) @ sp.diags(s_z)
    row_max = np.asarray(abs(J).max(axis=1).todense()).ravel() if J.shape[0] else np.zeros(0)
    s_g = 1.0 / np.where(row_max > 1e-12, row_max, 1.0)
    f_max = np.max(np.abs(np.asarray(cost_gradient, dtype=float) * s_z), initial=0.0)
    return s_z, s_g, (1.0 / f_max if f_max > 1.0 else 1.0)


def _to_scipy(sparsity: ca.Sparsity) -> sp.csc_matrix:
    rows, cols = sparsity.get_triplet()
    return sp.csc_matrix((np.ones(len(rows), dtype=bool), (rows, cols)), shape=sparsity.shape)
