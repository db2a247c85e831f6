"""A sparse line-search SQP of the library's own (``solver="sqp"`` on the CasADi backend).

The report solves its formulations with a sparse SQP method (SNOPT's class). This module is a
readable member of that class over the scaled NLP of :mod:`dynopt_lite.nlp`::

    minimize f(y)   subject to   lbg <= g(y) <= ubg,   lby <= y <= uby.

One iteration at (y, lam) reads as follows (CasADi's sign convention: the Lagrangian is
L = f + lam_g' g + lam_y' y, and a multiplier is positive at an active upper bound):

1. **Derivatives**, compiled once by CasADi from the same traced formulation code that IPOPT gets:
   the gradient c = grad f(y), the sparse Jacobian A = dg/dy and the exact sparse Hessian
   H = hess_yy (f + lam_g' g).
2. **Regularization** (IPOPT's inertia correction, on the SQP's working set W: the equality rows and
   the inequality rows active in the last QP): the smallest delta in 0, delta_min, 10 delta_min, ...
   (from the larger of a third of the last one used and the proximal weight below) for which

       K = [[H + delta I, A'], [A, -D]],   D_i = 1e-10 for rows i in W, 1e10 for the others,

   has n positive and m negative eigenvalues, counted from the pivots of a sparse LDL'
   factorization. Then H + delta I is positive definite on the null space of the working set's rows
   (a row outside W only adds A_i' A_i / 1e10): the QP is convex where its solution lies, and the
   Hessian keeps its sparsity (small blocks per grid point plus a few dense design and peak
   columns), which eigenvalue clipping of the whole matrix would not. The **proximal weight**
   (option ``proximal``, a Levenberg-Marquardt term) starts at 1, is multiplied by 10 after a step
   cut below 1/4 and divided by 10 after a full one: far from a solution it keeps the steps where
   the QP model holds (on the gait it decides which local optimum the SQP reaches), near one it
   vanishes and the plain SQP step remains.
3. **QP**: the step d and the QP's multipliers (mu_y, mu_g) solve

       minimize   1/2 d' (H + delta I) d + c' d
       subject to lbg - g <= A d <= ubg - g,   lby - y <= d <= uby - y.

   First by the **working-set step** (:meth:`SQP.working_set_step`): the equality-constrained QP on
   the last QP's working set (rows and bounds) by one sparse KKT solve with LDL'; if its inactive
   rows and bounds hold and its multipliers have the right signs, it is the QP's solution (a few
   bulk updates of the set are tried first). Otherwise by a sparse QP solver that CasADi bundles
   (PIQP, a proximal interior-point method, by default), whose point is then **polished** by the
   working-set step on its own active set: the same step, with multipliers of linearly dependent
   active rows near their minimum-norm values (an interior-point QP solver drifts along their
   unbounded ray). If the QP's active set differs from W and its KKT matrix lacks the inertia of
   step 2, delta is raised and the QP solved again (at most three times; a working-set step is then
   replaced by the QP solver at the same delta); so is it if the step has negative curvature
   d' (H + delta I) d <= 0, which nearly dependent rows can hide from the inertia test. If the QP
   solver fails, delta is raised a hundredfold (at most three times), and the next iteration
   starts from that delta; if it still fails, the **elastic QP** is solved (SNOPT's elastic mode):
   every row gets slacks s+, s- >= 0 (lbg - g <= A d + s+ - s- <= ubg - g) and the objective gets
   sum_i nu_i (s+_i + s-_i), so that it always has a solution; nu is raised tenfold (up to 1e8)
   while the elastic step does not decrease the linearized violation sum(s+ + s-).
4. **Line search** on the l1 merit function with one penalty per row (Powell's, as in SLSQP)

       phi(y) = f(y) + sum_i nu_i v_i(y),   v_i(y) = max(lbg_i - g_i(y), g_i(y) - ubg_i, 0),

   nu_i = max(1.1 |mu_i|, (nu_i + 1.1 |mu_i|) / 2) (not lowered after an elastic QP), all raised
   together if the step is no descent direction until the QP model of phi decreases (Nocedal and
   Wright, eq. 18.36). The slope is D = c' d - sum_i nu_i (v_i(y) - v_lin_i) (v_lin: the elastic
   slacks, zero for a feasible QP), and the step length alpha = 1, 1/2, 1/4, ... is the first that
   satisfies Armijo's condition phi(y + alpha d) <= phi(y) + 1e-4 alpha D. If the full step fails
   (the Maratos effect of curved constraints), one second-order correction is tried first: the QP
   again with the constraint values g(y + d) - A d in place of g(y), and y + d_soc accepted if it
   satisfies Armijo's condition with alpha = 1.
5. **Update**: y <- y + alpha d, lam <- lam + alpha (mu - lam).

It stops with success (status ``"converged"``) when the primal infeasibility (the largest bound
violation of g and y, scaled units) is at most ``constr_viol_tol`` and both the dual infeasibility
|c + A' lam_g + lam_y|_inf and the complementarity (the largest |multiplier| times the distance of
its row or variable to the bound the multiplier's sign names) are at most ``tol * s_d``,
s_d = max(1, mean |lam| / 100) (IPOPT's scaling); otherwise with the status of what stopped it:
``"iteration_limit"``, ``"time_limit"`` (``max_wall_time``), ``"qp_failed"`` (no QP solution even
in elastic mode), ``"regularization_failed"`` (no delta up to ``delta_max`` gave the inertia),
``"line_search_failed"`` (no step length down to 1e-10 decreased phi) or ``"infeasible"`` (the
linearized constraints are infeasible and the elastic QP does not decrease their violation: a
stationary point of the constraint violation).

CasADi's LDL' prints a warning on stderr for every zero pivot; in the inertia test a zero pivot is an
expected answer, so that one warning is dropped (:func:`zero_pivots_quiet`).

Every iteration is recorded (:attr:`dynopt_lite.solvers.RawResult.history`, one dict per iterate):
objective, primal and dual infeasibility, complementarity, merit value and largest penalty, and for
the iterations that took a step the step length, regularization delta, QP status (``"working_set"``
for a step of the working-set step alone) and solves, elastic mode, second-order correction, the
number of active inequality rows and of rows whose active status changed since the last QP (the
active-set changes), and the time of the iteration by part (``time_derivatives_s``,
``time_regularization_s``, ``time_working_set_s``, ``time_qp_s``, ``time_line_search_s``).
"""

from __future__ import annotations

import contextlib
import io
import sys
import time

import casadi as ca
import numpy as np

from . import RawResult

#: options of :func:`solve` and their defaults
DEFAULTS = {
    "max_iter": 200,  # SQP iterations
    "max_wall_time": np.inf,  # s, wall time of the solve
    "tol": 1e-6,  # dual infeasibility, relative to max(1, mean |lam| / 100) as in IPOPT
    "constr_viol_tol": 1e-8,  # primal infeasibility, in scaled units
    "qpsol": "piqp",  # a convex QP solver of casadi.conic (not "highs": it can kill the process)
    "qpsol_options": {},  # passed to casadi.conic
    "delta_min": 1e-8,  # smallest nonzero Hessian regularization
    "proximal": 1.0,  # first weight of the proximal term delta I (0: none), adapted to the step lengths
    "delta_max": 1e8,  # largest; beyond it the solve stops with "regularization_failed"
    "second_order_correction": True,
    "working_set_step": True,  # try the last QP's working set by one KKT solve before the QP solver
    "verbose": False,  # print one line per iteration
}
#: QP solvers of ``casadi.conic`` that the SQP accepts (sparse convex QP; "highs" only when asked for by
#: name: it can kill the process, see :data:`DEFAULTS`)
QP_SOLVERS = ("piqp", "osqp", "qrqp", "proxqp", "qpoases", "daqp", "ipqp", "highs")
#: QP solver options by plugin (merged under the caller's ``qpsol_options``)
QP_DEFAULTS = {
    "piqp": {"piqp": {"eps_abs": 1e-8, "eps_rel": 1e-9, "max_iter": 200}},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000, "polish": True}},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "proxqp": {},
    "qpoases": {"sparse": True, "printLevel": "none"},
}
ARMIJO = 1e-4
#: factors of the proximal weight after a step cut below 1/4 and after a full step
PROXIMAL_UP, PROXIMAL_DOWN = 10.0, 10.0
#: largest proximal weight
PROXIMAL_MAX = 1e4
#: regularization -EPS_W I of the working-set rows in the KKT solve of the working-set step (removed
#: again by iterative refinement; it keeps the multipliers of linearly dependent rows bounded)
EPS_W = 1e-10
#: diagonal weight that holds a variable of the working set at its bound in that KKT solve
FIX_WEIGHT = 1e10
#: feasibility tolerance (scaled units) of a working-set step's inactive rows and bounds
WS_PRIMAL_TOL = 1e-9
#: refinement steps and active-set updates of one working-set step
WS_REFINEMENTS = 3
WS_UPDATES = 3
#: largest penalty of the elastic QP before the linearized constraints are declared infeasible
NU_MAX = 1e8
MIN_STEP = 1e-10


def check_options(options: dict) -> dict:
    """``options`` over :data:`DEFAULTS`; a ValueError names an unknown option and the allowed ones."""
    unknown = sorted(set(options) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown option {unknown[0]!r} of solver 'sqp'; allowed: {', '.join(DEFAULTS)}")
    merged = {**DEFAULTS, **options}
    if not isinstance(merged["qpsol"], str) or merged["qpsol"] not in QP_SOLVERS or not ca.has_conic(merged["qpsol"]):
        available = ", ".join(repr(name) for name in QP_SOLVERS if ca.has_conic(name))
        raise ValueError(
            f"sqp option qpsol must be one of {available} (the convex QP solvers of casadi.conic installed here); "
            f"got {merged['qpsol']!r}"
        )
    if not isinstance(merged["qpsol_options"], dict):
        raise TypeError("sqp option qpsol_options must be a dict")
    for name in ("second_order_correction", "working_set_step", "verbose"):
        if not isinstance(merged[name], (bool, np.bool_)):
            raise TypeError(f"sqp option {name} must be True or False; got {merged[name]!r}")
    for name in ("max_iter",):
        if not isinstance(merged[name], (int, np.integer)) or merged[name] < 0:
            raise ValueError(f"sqp option {name} must be a non-negative integer; got {merged[name]!r}")
    if not isinstance(merged["proximal"], (int, float, np.floating)) or not merged["proximal"] >= 0:
        raise ValueError(f"sqp option proximal must be a non-negative number; got {merged['proximal']!r}")
    for name in ("max_wall_time", "tol", "constr_viol_tol", "delta_min", "delta_max"):
        value = merged[name]
        if not isinstance(value, (int, float, np.floating)) or not value > 0:
            raise ValueError(f"sqp option {name} must be a positive number; got {value!r}")
    return merged


@contextlib.contextmanager
def zero_pivots_quiet():
    """Drop CasADi's warning "LDL factorization has zeros in D" (printed on stderr for every singular
    matrix, which CasADi's ldl has no option to silence): in the inertia check a zero pivot is an
    expected answer (a singular K fails the test), and the working-set step checks its own result.
    Any other output on stderr passes through."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            yield
    finally:
        lines = captured.getvalue().splitlines(True)
        other = [line for line in lines if "LDL factorization has zeros in D" not in line]
        if other:
            sys.stderr.write("".join(other))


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
        ones = ca.DM.ones
        self.kkt_sparsity = ca.blockcat(
            [[ones(hess.sparsity()), ones(jac.sparsity().T)], [ones(jac.sparsity()), ca.DM.eye(self.m)]]
        ).sparsity()
        # where each nonzero of the KKT matrix comes from in [H's nonzeros, A's nonzeros, D], so that
        # kkt() assembles it by indexing instead of concatenating matrices
        nh, nj = self.hess_sparsity.nnz(), self.jac_sparsity.nnz()
        marker_h = ca.DM(self.hess_sparsity, np.arange(1, nh + 1, dtype=float))
        marker_a = ca.DM(self.jac_sparsity, np.arange(nh + 1, nh + nj + 1, dtype=float))
        marker_d = ca.DM(ca.Sparsity.diag(self.m), np.arange(nh + nj + 1, nh + nj + self.m + 1, dtype=float))
        marker = ca.blockcat([[marker_h, marker_a.T], [marker_a, marker_d]])
        assert marker.sparsity() == self.kkt_sparsity
        self._kkt_source = np.array(marker.nonzeros()).astype(int) - 1
        self._hess_diagonal = np.array(ca.diag(marker_h).nonzeros()).astype(int) - 1
        assert self._hess_diagonal.size == self.n  # the Hessian's diagonal is structural (delta I)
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

    def kkt(self, H, A, D, diagonal=None):
        """The KKT matrix [[H + diag(diagonal), A'], [A, -diag(D)]] with :attr:`kkt_sparsity`."""
        h = np.array(H.nonzeros())
        if diagonal is not None:
            h[self._hess_diagonal] += diagonal
        values = np.concatenate([h, np.array(A.nonzeros()), -np.asarray(D, dtype=float)])
        return ca.DM(self.kkt_sparsity, values[self._kkt_source])


def solve(nlp, y0, options: dict | None = None, multipliers=None) -> RawResult:
    """Solve the scaled NLP ``nlp`` from ``y0`` by the SQP of the module docstring.

    Parameters
    ----------
    nlp : dynopt_lite.nlp.NLP
    y0 : array
        Scaled starting point.
    options : dict, optional
        Keys of :data:`DEFAULTS`.
    multipliers : (lam_y, lam_g), optional
        Starting multipliers (warm start), CasADi's sign convention.
    """
    return BuiltSQP(nlp, options).run(nlp, y0, multipliers)


class BuiltSQP:
    """The SQP's compiled functions of one NLP and its checked options, built once and run for every
    member of a family of NLPs that differ only in parameter values and bounds (a
    :class:`dynopt_lite.resolve.Resolver`, as ``casadi.nlpsol`` is for IPOPT)."""

    def __init__(self, nlp, options: dict | None = None):
        self.opts = check_options(dict(options or {}))
        self.problem = ScaledNLP(nlp)

    def run(self, nlp, y0, multipliers=None) -> RawResult:
        """Solve ``nlp`` (the built NLP or a rebinding of it) from the scaled point ``y0``."""
        self.problem.update(nlp)
        return SQP(self.problem, self.opts).run(np.asarray(y0, dtype=float), multipliers)


class SQP:
    """The iteration of the module docstring over a :class:`ScaledNLP`."""

    def __init__(self, problem: ScaledNLP, opts: dict):
        self.p, self.opts = problem, opts
        qp_opts = {"error_on_fail": False, **QP_DEFAULTS.get(opts["qpsol"], {}), **opts["qpsol_options"]}
        self.qp = ca.conic("sqp_qp", opts["qpsol"], {"h": problem.hess_sparsity, "a": problem.jac_sparsity}, qp_opts)
        self.qp_options, self._elastic_qp = qp_opts, None
        self.kkt_ldl = ca.Linsol("sqp_kkt_ldl", "ldl", problem.kkt_sparsity)
        self.ws_ldl = ca.Linsol("sqp_working_set_ldl", "ldl", problem.kkt_sparsity)
        self._factorized = False
        self.timing = {"derivatives": 0.0, "regularization": 0.0, "working_set": 0.0, "qp": 0.0, "line_search": 0.0}

    # -- the parts of one iteration -----------------------------------------------------------------
    def violation(self, g):
        """Constraint violation of every row of g (zero where the bounds hold)."""
        _, _, lbg, ubg = self.p.bounds
        return np.maximum(np.maximum(lbg - g, g - ubg), 0.0)

    @staticmethod
    def complementarity(values, lam, bounds):
        """The largest product of a multiplier and the distance of its value to the bound it belongs to
        (a negative multiplier to the lower bound, a positive one to the upper); infinite for a
        multiplier of an infinite bound."""
        lower, upper = bounds
        with np.errstate(invalid="ignore"):
            gap = np.where(lam < 0, values - lower, np.where(lam > 0, upper - values, 0.0))
            products = np.where(lam != 0, np.abs(lam) * np.abs(gap), 0.0)
        return float(np.max(np.nan_to_num(products, nan=np.inf), initial=0.0))

    def regularized_hessian(self, y, lam_g, A, working, first_delta):
        """Step 2: (delta, H + delta I) for the smallest delta in first_delta, 10
        first_delta, ... (0, delta_min, ... if first_delta is 0) that gives the KKT matrix of the
        working set the inertia (n, m, 0), by the signs of the pivots of its sparse LDL' factorization;
        (None, None) if none up to delta_max does."""
        p, o = self.p, self.opts
        candidates = [0.0] if first_delta == 0.0 else []
        delta = max(first_delta, o["delta_min"])
        while delta <= o["delta_max"]:
            candidates.append(delta)
            delta *= 10
        # rows of the working set are constraints of the KKT matrix; the others are weighted off by a
        # large diagonal (their Schur complement A_i' A_i / 1e10 is negligible)
        lower = np.where(working, 1e-10, 1e10)
        for delta in candidates:
            H = p.hessian(y, p.params, lam_g, delta)
            if self.has_inertia(p.kkt(H, A, lower)):
                return delta, H
        return None, None

    def has_inertia(self, K) -> bool:
        """True if K has n positive and m negative eigenvalues (no zero one)."""
        start = time.perf_counter()
        if not self._factorized:
            self.kkt_ldl.sfact(K)  # the symbolic factorization: once, the sparsity never changes
            self._factorized = True
        try:
            with zero_pivots_quiet():
                self.kkt_ldl.nfact(K)
            right = self.kkt_ldl.neig(K) == self.p.m and self.kkt_ldl.rank(K) == self.p.n + self.p.m
        except RuntimeError:
            right = False
        self.timing["regularization"] += time.perf_counter() - start
        return right

    def sides(self, mu_y, mu_g, lam_size):
        """The working set of a QP solution: for every row and every variable -1 (at its lower bound),
        +1 (at its upper bound) or 0 (inactive), from the signs of the multipliers larger than
        1e-8 lam_size; equality rows and fixed variables (equal bounds) are always in it (side +1)."""
        p = self.p
        lby, uby = p.bounds[:2]
        threshold = 1e-8 * lam_size
        row = np.where(np.abs(mu_g) > threshold, np.sign(mu_g), 0.0).astype(int)
        row[p.equality] = 1
        var = np.where(np.abs(mu_y) > threshold, np.sign(mu_y), 0.0).astype(int)
        var[lby == uby] = 1
        return row, var

    def working_set_step(self, H, c, A, g, y, sides, lam_size):
        """The QP's solution if ``sides`` (rows and bounds of :meth:`sides`) is its working set, by one
        sparse KKT solve; None if it is not.

        The equality-constrained QP on the working set W (its rows held at their active bound, its
        variables fixed at theirs) is solved by CasADi's sparse LDL' on the KKT matrix of step 2's
        sparsity, [[H + FIX_WEIGHT E_F, A'], [A, -D]] (E_F: the diagonal of W's variables; D_i =
        EPS_W for W's rows, 1e10 for the others), with iterative refinement towards the KKT system
        without the regularization; the small EPS_W keeps the multipliers of linearly dependent rows
        of W near their minimum-norm values instead of an unbounded ray. If multipliers of W have
        the wrong sign, those rows and bounds leave W; else if inactive rows or bounds are violated,
        they join it; the solve is repeated, at most ``WS_UPDATES`` times. With H positive
        definite on the null space of W's rows (step 2), a point that passes both checks is the QP's
        unique solution; otherwise the QP solver takes over. Returns (d, mu_y, mu_g, sides).
        """
        p = self.p
        lby, uby, lbg, ubg = p.bounds
        start = time.perf_counter()
        Hs, As = H.sparse().tocsc(), A.sparse().tocsr()
        row_side, var_side = (np.array(s) for s in sides)
        lower_g, upper_g = lbg - g, ubg - g
        lower_y, upper_y = lby - y, uby - y
        sign_tol = 1e-8 * lam_size
        inequality = np.ones(p.m, dtype=bool)
        inequality[p.equality] = False
        result = None
        for _ in range(WS_UPDATES + 1):
            rows = np.flatnonzero(row_side)
            fixed = var_side != 0
            free = np.flatnonzero(~fixed)
            b = np.where(row_side[rows] < 0, lower_g[rows], upper_g[rows])
            if np.any(~np.isfinite(b)):
                break
            d = np.zeros(p.n)
            d[fixed] = np.where(var_side[fixed] < 0, lower_y[fixed], upper_y[fixed])
            if np.any(~np.isfinite(d)):
                break
            in_w = row_side != 0
            K = p.kkt(H, A, np.where(in_w, EPS_W, 1e10), np.where(fixed, FIX_WEIGHT, 0.0))
            target = np.zeros(p.m)
            target[rows] = b
            rhs = np.concatenate([np.where(fixed, FIX_WEIGHT * d, -c), target])
            with zero_pivots_quiet():
                x = np.ravel(np.array(self.ws_ldl.solve(K, ca.DM(rhs))))
            d[free], mu_g = x[free], np.where(in_w, x[p.n :], 0.0)
            scale = max(1.0, float(np.max(np.abs(c), initial=0.0)))
            row_scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
            for _ in range(WS_REFINEMENTS):  # towards the KKT system without the regularization
                r_x = np.where(fixed, 0.0, -c - Hs @ d - As.T @ mu_g)
                r_g = np.where(in_w, target - As @ d, 0.0)
                if np.max(np.abs(r_x)) <= 1e-10 * scale and np.max(np.abs(r_g)) <= 0.1 * WS_PRIMAL_TOL * row_scale:
                    break  # accurate enough: each refinement costs a factorization
                with zero_pivots_quiet():
                    x = np.ravel(np.array(self.ws_ldl.solve(K, ca.DM(np.concatenate([r_x, r_g])))))
                d[free] += x[free]
                mu_g += np.where(in_w, x[p.n :], 0.0)
            if not (np.all(np.isfinite(d)) and np.all(np.isfinite(mu_g))):
                break
            r = c + Hs @ d + As.T @ mu_g
            mu_y = np.zeros(p.n)
            mu_y[fixed] = -r[fixed]
            # accuracy of the solve: stationarity on the free variables, W's rows at their bounds
            Ad = As @ d
            if (
                np.max(np.abs(r[free]), initial=0.0) > 1e-8 * scale
                or np.max(np.abs(Ad[rows] - b), initial=0.0) > WS_PRIMAL_TOL * row_scale
            ):
                break
            # primal feasibility of the rows and bounds outside W, multiplier signs on W
            viol_g = np.where(row_side == 0, np.maximum(lower_g - Ad, Ad - upper_g), -np.inf)
            viol_y = np.where(~fixed, np.maximum(lower_y - d, d - upper_y), -np.inf)
            wrong_g = np.where(inequality & (row_side != 0), -row_side * mu_g, -np.inf)
            wrong_y = np.where(fixed & (lby != uby), -var_side * mu_y, -np.inf)
            worst = [
                float(np.max(viol_g, initial=-np.inf)) / WS_PRIMAL_TOL,
                float(np.max(viol_y, initial=-np.inf)) / WS_PRIMAL_TOL,
                float(np.max(wrong_g, initial=-np.inf)) / sign_tol,
                float(np.max(wrong_y, initial=-np.inf)) / sign_tol,
            ]
            which = int(np.argmax(worst))
            if worst[which] <= 1.0:
                result = d, mu_y, mu_g, (row_side, var_side)
                break
            if which >= 2:  # the rows and bounds whose multipliers have the wrong sign leave W
                row_side[wrong_g > sign_tol] = 0
                var_side[wrong_y > sign_tol] = 0
            else:  # the violated inactive rows and bounds join W at the bound they violate
                violated = viol_g > WS_PRIMAL_TOL
                row_side[violated] = np.where(lower_g[violated] - Ad[violated] > 0, -1, 1)
                violated = viol_y > WS_PRIMAL_TOL
                var_side[violated] = np.where(lower_y[violated] - d[violated] > 0, -1, 1)
        self.timing["working_set"] += time.perf_counter() - start
        return result

    def solve_qp(self, H, c, A, g, y, lam, nu=None):
        """Step 3: the QP at y with constraint values g, warm-started from multipliers lam = (lam_y,
        lam_g); returns (d, mu_y, mu_g, linearized violation, ok, status, iterations).

        With a penalty ``nu`` it solves the elastic QP instead (SNOPT's elastic mode, for an infeasible
        linearization): every row gets slacks s+, s- >= 0 (lbg - g <= A d + s+ - s- <= ubg - g) and the
        objective gets nu * sum(s+ + s-), the l1 penalty of the merit function, so the QP is always
        feasible and its step decreases the merit function whenever it decreases the linearized
        violation sum(s+ + s-).
        """
        p = self.p
        lby, uby, lbg, ubg = p.bounds
        bounds = {"lba": lbg - g, "uba": ubg - g, "lbx": lby - y, "ubx": uby - y}
        if nu is None:
            qp, args = self.qp, {"h": H, "g": c, "a": A, "lam_x0": lam[0], "lam_a0": lam[1], **bounds}
        else:
            m = p.m
            qp = self.elastic_qp()
            eye = ca.DM.eye(m)
            args = {
                "h": ca.diagcat(H, ca.DM(2 * m, 2 * m)),
                "a": ca.horzcat(A, eye, -eye),
                "g": np.concatenate([c, np.broadcast_to(nu, m), np.broadcast_to(nu, m)]),
                "lba": bounds["lba"],
                "uba": bounds["uba"],
                "lbx": np.concatenate([bounds["lbx"], np.zeros(2 * m)]),
                "ubx": np.concatenate([bounds["ubx"], np.full(2 * m, np.inf)]),
                "lam_a0": lam[1],
                "lam_x0": np.concatenate([lam[0], np.zeros(2 * m)]),
            }
        start = time.perf_counter()
        out = qp(**args)
        self.timing["qp"] += time.perf_counter() - start
        stats = qp.stats()
        x = np.ravel(np.array(out["x"]))
        d, slack = x[: p.n], x[p.n :]
        mu_y, mu_g = np.ravel(np.array(out["lam_x"]))[: p.n], np.ravel(np.array(out["lam_a"]))
        ok = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
        # the linearized violation of every row: the elastic slacks s+ + s- (zero for the plain QP)
        slack = np.maximum(slack, 0.0)
        linear_violation = slack[: p.m] + slack[p.m :] if slack.size else np.zeros(p.m)
        return (
            d,
            mu_y,
            mu_g,
            linear_violation,
            ok,
            str(stats.get("return_status", "")),
            int(stats.get("iter_count", -1)),
        )

    def elastic_qp(self):
        """The conic of the elastic QP (built on first use)."""
        if self._elastic_qp is None:
            p, m = self.p, self.p.m
            h = ca.diagcat(p.hess_sparsity, ca.Sparsity(2 * m, 2 * m))
            a = ca.horzcat(p.jac_sparsity, ca.Sparsity.diag(m), ca.Sparsity.diag(m))
            self._elastic_qp = ca.conic("sqp_elastic_qp", self.opts["qpsol"], {"h": h, "a": a}, self.qp_options)
        return self._elastic_qp

    def merit(self, y, nu):
        """phi(y) = f(y) + sum_i nu_i v_i(y) and the values f, g."""
        f, g = self.p.values(y, self.p.params)
        f, g = float(f), np.ravel(np.array(g))
        return f + float(nu @ self.violation(g)), f, g

    # -- the loop ---------------------------------------------------------------------------------------
    def run(self, y, multipliers=None) -> RawResult:
        p, o = self.p, self.opts
        lby, uby = p.bounds[:2]
        start = time.perf_counter()
        y = np.clip(y, lby, uby)
        lam_y, lam_g = (
            (np.zeros(p.n), np.zeros(p.m))
            if multipliers is None
            else (np.array(multipliers[0], dtype=float), np.array(multipliers[1], dtype=float))
        )
        nu, delta, active = np.ones(p.m), 0.0, None
        proximal = o["proximal"]  # the proximal term's weight (the smallest delta of step 2)
        qp_sides = None  # the working set of the last QP solution (rows, bounds), see SQP.sides
        history = []
        status, message = "iteration_limit", f"iteration limit ({o['max_iter']}) reached"
        iteration = 0
        while True:
            # step 1 and the convergence test
            t0, before = time.perf_counter(), dict(self.timing)
            f, g, c, A = p.first(y, p.params)
            f, g, c = float(f), np.ravel(np.array(g)), np.ravel(np.array(c))
            viol = self.violation(g)
            primal = float(max(np.max(viol, initial=0.0), np.max(np.maximum(lby - y, y - uby), initial=0.0)))
            dual = float(np.max(np.abs(c + np.ravel(np.array(ca.mtimes(A.T, ca.DM(lam_g)))) + lam_y), initial=0.0))
            lam_size = max(1.0, float(np.max(np.abs(lam_g), initial=0.0)), float(np.max(np.abs(lam_y), initial=0.0)))
            # IPOPT's scaling of the dual infeasibility: the mean multiplier size over 100, at least 1
            dual_scale = max(1.0, (float(np.sum(np.abs(lam_g))) + float(np.sum(np.abs(lam_y)))) / (p.n + p.m) / 100)
            complementarity = max(
                self.complementarity(g, lam_g, p.bounds[2:]), self.complementarity(y, lam_y, (lby, uby))
            )
            entry = {
                "iteration": iteration,
                "objective": f,
                "primal_infeasibility": primal,
                "dual_infeasibility": dual,
                "complementarity": complementarity,
                "merit": f + float(nu @ viol),
                "penalty": float(np.max(nu, initial=0.0)),
            }
            history.append(entry)
            if primal <= o["constr_viol_tol"] and max(dual, complementarity) <= o["tol"] * dual_scale:
                status, message = (
                    "converged",
                    (
                        f"converged in {iteration} iterations: primal infeasibility "
                        f"{primal:.2e}, dual infeasibility {dual:.2e}"
                    ),
                )
                break
            if iteration >= o["max_iter"]:
                break
            if time.perf_counter() - start > o["max_wall_time"]:
                status, message = "time_limit", f"wall-time limit ({o['max_wall_time']} s) reached"
                break
            # step 2
            t1 = time.perf_counter()
            self.timing["derivatives"] += t1 - t0
            if qp_sides is None:
                working = np.zeros(p.m, dtype=bool)
                working[p.equality] = True
                working[p.inequality] = np.abs(lam_g[p.inequality]) > 1e-8 * lam_size
            else:
                working = qp_sides[0] != 0
            first = 0.0 if delta == 0.0 else max(o["delta_min"], delta / 3)
            if proximal >= o["delta_min"]:
                first = max(first, proximal)
            # steps 2 and 3, again with a larger delta while the QP's active set makes the regularized
            # Hessian indefinite on its null space (at most three times)
            sides_try, working_set_used = qp_sides, False
            for attempt in range(4):
                delta, H = self.regularized_hessian(y, lam_g, A, working, first)
                if delta is None:
                    break
                step = None
                if o["working_set_step"] and sides_try is not None:
                    step = self.working_set_step(H, c, A, g, y, sides_try, lam_size)
                elastic, working_set_used = False, step is not None
                if step is not None:
                    d, mu_y, mu_g, sides = step
                    linear_violation, ok, qp_status, qp_iterations = np.zeros(p.m), True, "working_set", 0
                else:
                    d, mu_y, mu_g, linear_violation, ok, qp_status, qp_iterations = self.solve_qp(
                        H, c, A, g, y, (lam_y, lam_g)
                    )
                    retries = 0
                    while not ok and retries < 3:  # a QP nonconvex off the working set: larger deltas
                        delta_up, H_up = self.regularized_hessian(y, lam_g, A, working, max(1e-2, 100 * delta))
                        if delta_up is None:
                            break
                        delta, H, retries = delta_up, H_up, retries + 1
                        d, mu_y, mu_g, linear_violation, ok, qp_status, qp_iterations = self.solve_qp(
                            H, c, A, g, y, (lam_y, lam_g)
                        )
                    if retries:  # the QP solver needed a larger delta: start the next iteration there
                        proximal = max(proximal, delta * PROXIMAL_DOWN)
                    elastic = not ok
                    while elastic:  # elastic mode if the QP has no solution; nu raised until it helps
                        d, mu_y, mu_g, linear_violation, ok, qp_status, qp_iterations = self.solve_qp(
                            H, c, A, g, y, (lam_y, lam_g), nu
                        )
                        if not ok or np.sum(linear_violation) < (1 - 1e-6) * np.sum(viol):
                            break
                        if np.max(nu) >= NU_MAX:
                            break
                        nu = 10 * nu
                    sides = self.sides(mu_y, mu_g, lam_size)
                    if ok and not elastic and o["working_set_step"]:
                        # the QP solver's point, polished on its working set: the same step with the
                        # minimum-norm multipliers of linearly dependent active rows
                        polished = self.working_set_step(H, c, A, g, y, sides, lam_size)
                        if polished is not None:
                            d, mu_y, mu_g, sides = polished
                            qp_status += ", polished"
                if ok and attempt < 3 and np.any(d) and float(d @ np.ravel(np.array(ca.mtimes(H, ca.DM(d))))) <= 0:
                    # negative curvature along the step, which the inertia test of the working set
                    # missed (nearly dependent rows): a larger delta
                    first = max(o["delta_min"], 10 * delta)
                    continue
                qp_working = sides[0] != 0
                if not ok or np.array_equal(qp_working, working) or attempt == 3:
                    break
                if self.has_inertia(p.kkt(H, A, np.where(qp_working, 1e-10, 1e10))):
                    break
                if working_set_used:  # a working set without the inertia: the QP solver, same delta
                    sides_try, first = None, delta
                else:
                    sides_try, working, first = sides, qp_working, max(o["delta_min"], 10 * delta)
            t3, qp_time_before, ws_time_before = time.perf_counter(), self.timing["qp"], self.timing["working_set"]
            if delta is None:
                status, message = (
                    "regularization_failed",
                    ("no Hessian regularization up to delta_max gave the KKT matrix the inertia of a convex QP"),
                )
                break
            now_active = qp_working[p.inequality]
            entry.update(
                regularization=delta,
                qp_status=qp_status,
                qp_iterations=qp_iterations,
                working_set_step=working_set_used,
                elastic=elastic,
                qp_solves=attempt + 1,
                active_constraints=int(np.sum(now_active)),
                active_set_changes=int(np.sum(now_active != active)) if active is not None else int(np.sum(now_active)),
            )
            active = now_active
            if not ok:
                status = "qp_failed"
                message = f"the QP solver {o['qpsol']} found no step, even in elastic mode ({qp_status})"
                break
            infeasible = np.sum(linear_violation) >= (1 - 1e-6) * np.sum(viol) and primal > o["constr_viol_tol"]
            if elastic and infeasible:
                status, message = (
                    "infeasible",
                    (
                        "the linearized constraints are infeasible and the elastic QP "
                        "does not decrease their violation: a local minimum of the "
                        "constraint violation"
                    ),
                )
                break
            # step 4: the full step, one second-order correction, backtracking
            # Powell's penalties, one per row: at least 1.1 |mu_i|, else halfway down to it
            # (never lowered after an elastic QP, whose penalties were raised to make it decrease v)
            nu = np.maximum(1.1 * np.abs(mu_g), nu if elastic else (nu + 1.1 * np.abs(mu_g)) / 2)
            # and, if the step is no descent direction of the merit function with these penalties,
            # raised until the QP model of the merit function decreases (Nocedal and Wright, eq. 18.36):
            # c' d + max(d' H d, 0) / 2 <= (1 - rho) sum_i nu_i (v_i - v_lin_i), rho = 0.1
            decrease = viol - linear_violation
            if float(c @ d) - float(nu @ decrease) >= 0 and float(nu @ decrease) > 0:
                model = float(c @ d) + max(float(d @ np.ravel(np.array(ca.mtimes(H, ca.DM(d))))), 0.0) / 2
                nu = nu * max(1.0, model / (0.9 * float(nu @ decrease)))
            merit = f + float(nu @ viol)
            slope = float(c @ d) - float(nu @ decrease)
            alpha, y_new, soc = 1.0, None, False
            while alpha >= MIN_STEP:
                y_try = np.clip(y + alpha * d, lby, uby)
                merit_try, _, g_try = self.merit(y_try, nu)
                if merit_try <= merit + ARMIJO * alpha * slope:
                    y_new = y_try
                    break
                if alpha == 1.0 and o["second_order_correction"]:
                    g_shift = g_try - np.ravel(np.array(ca.mtimes(A, ca.DM(d))))
                    step = None
                    if o["working_set_step"] and not elastic:
                        step = self.working_set_step(H, c, A, g_shift, y, sides, lam_size)
                    if step is not None:
                        d_soc, mu_y_soc, mu_g_soc, sides_soc = step
                        ok_soc = True
                    else:
                        d_soc, mu_y_soc, mu_g_soc, _, ok_soc, _, _ = self.solve_qp(
                            H, c, A, g_shift, y, (mu_y, mu_g), nu if elastic else None
                        )
                        sides_soc = self.sides(mu_y_soc, mu_g_soc, lam_size)
                    if ok_soc:
                        y_soc = np.clip(y + d_soc, lby, uby)
                        if self.merit(y_soc, nu)[0] <= merit + ARMIJO * slope:
                            y_new, soc, mu_y, mu_g, sides = y_soc, True, mu_y_soc, mu_g_soc, sides_soc
                            break
                alpha /= 2
            t4 = time.perf_counter()
            self.timing["line_search"] += (
                t4 - t3 - (self.timing["qp"] - qp_time_before) - (self.timing["working_set"] - ws_time_before)
            )
            entry.update(
                step_length=alpha if y_new is not None else 0.0,
                second_order_correction=soc,
                merit=merit,
                penalty=float(np.max(nu, initial=0.0)),
                time_s=t4 - t0,
                **{f"time_{part}_s": self.timing[part] - before[part] for part in self.timing},
            )
            if o["verbose"]:
                print(
                    f"{iteration:4d} f={f:.8e} pr={primal:.2e} du={dual:.2e} delta={delta:.1e} "
                    f"alpha={alpha:.2e}{' soc' if soc else ''} nu={np.max(nu):.2e} "
                    f"active={entry['active_constraints']} "
                    f"changes={entry['active_set_changes']} qp={qp_status}{' elastic' if elastic else ''} "
                    f"solves={attempt + 1} t={t4 - t0:.2f}",
                    flush=True,
                )
            if y_new is None:
                status, message = "line_search_failed", "no step length down to 1e-10 decreased the l1 merit function"
                break
            # step 5
            y, qp_sides = y_new, sides
            # the proximal weight: larger after a cut step (the QP model was trusted too far), smaller
            # after a full one, until it falls below delta_min and the plain SQP step remains
            if alpha < 0.25:
                proximal = min(PROXIMAL_MAX, max(proximal, o["delta_min"]) * PROXIMAL_UP)
            elif alpha == 1.0:
                proximal /= PROXIMAL_DOWN
            lam_y = lam_y + alpha * (mu_y - lam_y)
            lam_g = lam_g + alpha * (mu_g - lam_g)
            iteration += 1
        raw = RawResult(y, status == "converged", status, message, iteration)
        raw.multipliers = (lam_y, lam_g)
        raw.history = history
        return raw
