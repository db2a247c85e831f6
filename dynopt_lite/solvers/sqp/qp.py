"""Step 3 of the SQP: the QP subproblem, by the working-set step or a sparse QP solver.

At the iterate y with constraint values g, gradient c, Jacobian A and regularized Hessian H (step 2),
the step d and the QP's multipliers (mu_y, mu_g) solve

    minimize   1/2 d' H d + c' d
    subject to lbg - g <= A d <= ubg - g,   lby - y <= d <= uby - y.

:class:`WorkingSetStep` solves it as the equality-constrained QP of a guessed working set (rows and
bounds held at their active sides) by one sparse KKT solve and accepts the answer only if it is the
QP's solution. :class:`ConicQP` solves it by a QP solver of ``casadi.conic`` (PIQP by default), and the
**elastic QP** (SNOPT's elastic mode) when the linearization is infeasible: every row gets slacks
s+, s- >= 0 (lbg - g <= A d + s+ - s- <= ubg - g) and the objective gets sum_i nu_i (s+_i + s-_i),
the l1 penalty of the merit function, so the QP always has a solution and its step decreases the merit
function whenever it decreases the linearized violation sum(s+ + s-).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import casadi as ca
import numpy as np

from .kkt import OTHER_ROW, zero_pivots_quiet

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


class QPSolution(NamedTuple):
    """A QP solver's answer: the step, its multipliers, the linearized violation of every row (the
    elastic slacks s+ + s-, zero for the plain QP), whether it succeeded, its status and iterations."""

    d: np.ndarray
    mu_y: np.ndarray
    mu_g: np.ndarray
    linear_violation: np.ndarray
    ok: bool
    status: str
    iterations: int


class WorkingSetSolution(NamedTuple):
    """The working-set step's answer: the QP's step, its multipliers and its working set."""

    d: np.ndarray
    mu_y: np.ndarray
    mu_g: np.ndarray
    sides: tuple


def sides(problem, mu_y, mu_g, lam_size):
    """The working set of a QP solution: for every row and every variable -1 (at its lower bound), +1 (at
    its upper bound) or 0 (inactive), from the signs of the multipliers larger than 1e-8 lam_size;
    equality rows and fixed variables (equal bounds) are always in it (side +1)."""
    lby, uby = problem.bounds[:2]
    threshold = 1e-8 * lam_size
    row = np.where(np.abs(mu_g) > threshold, np.sign(mu_g), 0.0).astype(int)
    row[problem.equality] = 1
    var = np.where(np.abs(mu_y) > threshold, np.sign(mu_y), 0.0).astype(int)
    var[lby == uby] = 1
    return row, var


class WorkingSetStep:
    """The QP's solution if a working set (rows and bounds of :func:`sides`) is the QP's, by one sparse
    KKT solve; None if it is not.

    The equality-constrained QP on the working set W (its rows held at their active bound, its
    variables fixed at theirs) is solved by CasADi's sparse LDL' on the KKT matrix of step 2's
    sparsity, [[H + FIX_WEIGHT E_F, A'], [A, -D]] (E_F: the diagonal of W's variables; D_i = EPS_W for
    W's rows, 1e10 for the others), with iterative refinement towards the KKT system without the
    regularization; the small EPS_W keeps the multipliers of linearly dependent rows of W near their
    minimum-norm values instead of an unbounded ray. If multipliers of W have the wrong sign, those
    rows and bounds leave W; else if inactive rows or bounds are violated, they join it; the solve is
    repeated, at most ``WS_UPDATES`` times. With H positive definite on the null space of W's rows
    (step 2), a point that passes both checks is the QP's unique solution; otherwise the QP solver
    takes over. Its time is added to ``timing["working_set"]``.
    """

    def __init__(self, problem, timing: dict):
        self.p, self.timing = problem, timing
        self.ldl = ca.Linsol("sqp_working_set_ldl", "ldl", problem.kkt_sparsity)

    def __call__(self, H, c, A, g, y, working_set, lam_size) -> WorkingSetSolution | None:
        p = self.p
        lby, uby, lbg, ubg = p.bounds
        start = time.perf_counter()
        Hs, As = H.sparse().tocsc(), A.sparse().tocsr()
        row_side, var_side = (np.array(s) for s in working_set)
        lower, upper = (lbg - g, lby - y), (ubg - g, uby - y)
        sign_tol = 1e-8 * lam_size
        inequality = np.ones(p.m, dtype=bool)
        inequality[p.equality] = False
        result = None
        for _ in range(WS_UPDATES + 1):
            solved = self.equality_qp(H, Hs, A, As, c, lower, upper, row_side, var_side)
            if solved is None:
                break
            d, mu_y, mu_g, Ad = solved
            # primal feasibility of the rows and bounds outside W, multiplier signs on W
            fixed = var_side != 0
            viol_g = np.where(row_side == 0, np.maximum(lower[0] - Ad, Ad - upper[0]), -np.inf)
            viol_y = np.where(~fixed, np.maximum(lower[1] - d, d - upper[1]), -np.inf)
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
                result = WorkingSetSolution(d, mu_y, mu_g, (row_side, var_side))
                break
            if which >= 2:  # the rows and bounds whose multipliers have the wrong sign leave W
                row_side[wrong_g > sign_tol] = 0
                var_side[wrong_y > sign_tol] = 0
            else:  # the violated inactive rows and bounds join W at the bound they violate
                violated = viol_g > WS_PRIMAL_TOL
                row_side[violated] = np.where(lower[0][violated] - Ad[violated] > 0, -1, 1)
                violated = viol_y > WS_PRIMAL_TOL
                var_side[violated] = np.where(lower[1][violated] - d[violated] > 0, -1, 1)
        self.timing["working_set"] += time.perf_counter() - start
        return result

    def equality_qp(self, H, Hs, A, As, c, lower, upper, row_side, var_side):
        """The equality-constrained QP of the working set (row_side, var_side): (d, mu_y, mu_g, A d), or
        None if a bound of the set is infinite or the solve is not accurate. ``lower`` and ``upper``
        are the QP's bounds (rows, variables); H and A come as CasADi matrices and as SciPy sparse
        matrices Hs, As."""
        p = self.p
        rows = np.flatnonzero(row_side)
        fixed = var_side != 0
        free = np.flatnonzero(~fixed)
        b = np.where(row_side[rows] < 0, lower[0][rows], upper[0][rows])
        if np.any(~np.isfinite(b)):
            return None
        d = np.zeros(p.n)
        d[fixed] = np.where(var_side[fixed] < 0, lower[1][fixed], upper[1][fixed])
        if np.any(~np.isfinite(d)):
            return None
        in_w = row_side != 0
        K = p.kkt(H, A, np.where(in_w, EPS_W, OTHER_ROW), np.where(fixed, FIX_WEIGHT, 0.0))
        target = np.zeros(p.m)
        target[rows] = b
        rhs = np.concatenate([np.where(fixed, FIX_WEIGHT * d, -c), target])
        with zero_pivots_quiet():
            x = np.ravel(np.array(self.ldl.solve(K, ca.DM(rhs))))
        d[free], mu_g = x[free], np.where(in_w, x[p.n :], 0.0)
        scale = max(1.0, float(np.max(np.abs(c), initial=0.0)))
        row_scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
        for _ in range(WS_REFINEMENTS):  # towards the KKT system without the regularization
            r_x = np.where(fixed, 0.0, -c - Hs @ d - As.T @ mu_g)
            r_g = np.where(in_w, target - As @ d, 0.0)
            if np.max(np.abs(r_x)) <= 1e-10 * scale and np.max(np.abs(r_g)) <= 0.1 * WS_PRIMAL_TOL * row_scale:
                break  # accurate enough: each refinement costs a factorization
            with zero_pivots_quiet():
                x = np.ravel(np.array(self.ldl.solve(K, ca.DM(np.concatenate([r_x, r_g])))))
            d[free] += x[free]
            mu_g += np.where(in_w, x[p.n :], 0.0)
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(mu_g))):
            return None
        r = c + Hs @ d + As.T @ mu_g
        mu_y = np.zeros(p.n)
        mu_y[fixed] = -r[fixed]
        # accuracy of the solve: stationarity on the free variables, W's rows at their bounds
        Ad = As @ d
        if (
            np.max(np.abs(r[free]), initial=0.0) > 1e-8 * scale
            or np.max(np.abs(Ad[rows] - b), initial=0.0) > WS_PRIMAL_TOL * row_scale
        ):
            return None
        return d, mu_y, mu_g, Ad


class ConicQP:
    """The QP and the elastic QP by a QP solver of ``casadi.conic`` (``options.qpsol``), over the
    sparsity of one :class:`dynopt_lite.solvers.sqp.problem.ScaledNLP`; the time of the solver calls is
    added to ``timing["qp"]``."""

    def __init__(self, problem, options, timing: dict):
        self.p, self.qpsol, self.timing = problem, options.qpsol, timing
        self.options = options.qp_options()
        sparsity = {"h": problem.hess_sparsity, "a": problem.jac_sparsity}
        self.plain = ca.conic("sqp_qp", self.qpsol, sparsity, self.options)
        self.elastic_conic = None

    def elastic(self):
        """The conic of the elastic QP (built on first use)."""
        if self.elastic_conic is None:
            p, m = self.p, self.p.m
            h = ca.diagcat(p.hess_sparsity, ca.Sparsity(2 * m, 2 * m))
            a = ca.horzcat(p.jac_sparsity, ca.Sparsity.diag(m), ca.Sparsity.diag(m))
            self.elastic_conic = ca.conic("sqp_elastic_qp", self.qpsol, {"h": h, "a": a}, self.options)
        return self.elastic_conic

    def __call__(self, H, c, A, g, y, lam, nu=None) -> QPSolution:
        """The QP at y with constraint values g, warm-started from multipliers lam = (lam_y, lam_g); with
        a penalty ``nu`` (one per row) the elastic QP."""
        p = self.p
        lby, uby, lbg, ubg = p.bounds
        bounds = {"lba": lbg - g, "uba": ubg - g, "lbx": lby - y, "ubx": uby - y}
        if nu is None:
            qp, args = self.plain, {"h": H, "g": c, "a": A, "lam_x0": lam[0], "lam_a0": lam[1], **bounds}
        else:
            m = p.m
            qp = self.elastic()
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
        return QPSolution(
            d,
            mu_y,
            mu_g,
            linear_violation,
            ok,
            str(stats.get("return_status", "")),
            int(stats.get("iter_count", -1)),
        )
