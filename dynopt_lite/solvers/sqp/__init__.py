"""A sparse line-search SQP of the library's own (``solver="sqp"`` on the CasADi backend).

The report solves its formulations with a sparse SQP method (SNOPT's class). This package is a
readable member of that class over the scaled NLP of :mod:`dynopt_lite.nlp`::

    minimize f(y)   subject to   lbg <= g(y) <= ubg,   lby <= y <= uby.

One iteration at (y, lam) reads as follows (CasADi's sign convention: the Lagrangian is
L = f + lam_g' g + lam_y' y, and a multiplier is positive at an active upper bound):

1. **Derivatives** (:mod:`.problem`), compiled once by CasADi from the same traced formulation code
   that IPOPT gets: the gradient c = grad f(y), the sparse Jacobian A = dg/dy and the exact sparse
   Hessian H = hess_yy (f + lam_g' g).
2. **Regularization** (:mod:`.kkt`; IPOPT's inertia correction, on the SQP's working set W: the
   equality rows and the inequality rows active in the last QP): the smallest delta in 0, delta_min,
   10 delta_min, ... (from the larger of a third of the last one used and the proximal weight below)
   for which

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
3. **QP** (:mod:`.qp`): the step d and the QP's multipliers (mu_y, mu_g) solve

       minimize   1/2 d' (H + delta I) d + c' d
       subject to lbg - g <= A d <= ubg - g,   lby - y <= d <= uby - y.

   First by the **working-set step** (:class:`.qp.WorkingSetStep`): the equality-constrained QP on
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
4. **Line search** (:mod:`.merit`) on the l1 merit function with one penalty per row (Powell's, as in
   SLSQP)

       phi(y) = f(y) + sum_i nu_i v_i(y),   v_i(y) = max(lbg_i - g_i(y), g_i(y) - ubg_i, 0),

   nu_i = max(1.1 |mu_i|, (nu_i + 1.1 |mu_i|) / 2) (not lowered after an elastic QP), all raised
   together if the step is no descent direction until the QP model of phi decreases (Nocedal and
   Wright, eq. 18.36). The slope is D = c' d - sum_i nu_i (v_i(y) - v_lin_i) (v_lin: the elastic
   slacks, zero for a feasible QP), and the step length alpha = 1, 1/2, 1/4, ... is the first that
   satisfies Armijo's condition phi(y + alpha d) <= phi(y) + 1e-4 alpha D. If the full step fails
   (the Maratos effect of curved constraints), one second-order correction is tried first: the QP
   again with the constraint values g(y + d) - A d in place of g(y), and y + d_soc accepted if it
   satisfies Armijo's condition with alpha = 1.
5. **Update**: y <- y + alpha d, lam <- lam + alpha (mu - lam) (with the corrected point and its QP's
   multipliers after a second-order correction), and the proximal weight of step 2 adapted.

:meth:`.loop.SQP.run` is this loop over one iterate record (:class:`.loop.Iterate`).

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

Every iteration is recorded (:mod:`.report`; :attr:`dynopt_lite.solvers.RawResult.history`, one dict
per iterate): objective, primal and dual infeasibility, complementarity, merit value and largest
penalty, and for the iterations that took a step the step length, regularization delta, QP status (``"working_set"``
for a step of the working-set step alone) and solves, elastic mode, second-order correction, the
number of active inequality rows and of rows whose active status changed since the last QP (the
active-set changes), and the time of the iteration by part (``time_derivatives_s``,
``time_regularization_s``, ``time_working_set_s``, ``time_qp_s``, ``time_line_search_s``) and in all
(``time_s``); with the option ``verbose`` also one printed line per iteration.

The options are :class:`.options.SQPOptions` (the keys of :data:`DEFAULTS`).
"""

from __future__ import annotations

import numpy as np

from .. import RawResult
from .kkt import zero_pivots_quiet
from .loop import NU_MAX, PROXIMAL_DOWN, PROXIMAL_MAX, PROXIMAL_UP, SQP, Iterate
from .merit import ARMIJO, MIN_STEP
from .options import DEFAULTS, QP_DEFAULTS, QP_SOLVERS, SQPOptions, check_options
from .problem import ScaledNLP
from .qp import EPS_W, FIX_WEIGHT, WS_PRIMAL_TOL, WS_REFINEMENTS, WS_UPDATES

__all__ = [
    "ARMIJO",
    "DEFAULTS",
    "EPS_W",
    "FIX_WEIGHT",
    "MIN_STEP",
    "NU_MAX",
    "PROXIMAL_DOWN",
    "PROXIMAL_MAX",
    "PROXIMAL_UP",
    "QP_DEFAULTS",
    "QP_SOLVERS",
    "WS_PRIMAL_TOL",
    "WS_REFINEMENTS",
    "WS_UPDATES",
    "SQP",
    "BuiltSQP",
    "Iterate",
    "SQPOptions",
    "ScaledNLP",
    "check_options",
    "solve",
    "zero_pivots_quiet",
]


def solve(nlp, y0, options: dict | None = None, multipliers=None) -> RawResult:
    """Solve the scaled NLP ``nlp`` from ``y0`` by the SQP of the package docstring.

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
