"""The SQP's iteration: the five steps of :mod:`dynopt_lite.solvers.sqp` over one iterate record.

:meth:`SQP.run` reads as those steps: **derivatives** and the convergence test (:meth:`SQP.derivatives`,
:meth:`SQP.stop_test`), **regularization** and **QP** (:meth:`SQP.regularized_qp`, with
:mod:`.kkt` and :mod:`.qp`), **line search** (:meth:`SQP.line_search`, with :mod:`.merit`) and
**update** (:meth:`SQP.update`). What an iteration carries to the next is an :class:`Iterate`; what
it computes at the iterate is a :class:`Point` and a :class:`Step`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import RawResult
from .kkt import InertiaTest, regularized_hessian, working_weights
from .merit import armijo_search, curvature, penalties, second_order_correction
from .options import SQPOptions
from .problem import ScaledNLP
from .qp import ConicQP, WorkingSetStep, sides
from .report import iterate_row, new_timing, qp_fields, search_fields, verbose_line

#: factors of the proximal weight after a step cut below 1/4 and after a full step
PROXIMAL_UP, PROXIMAL_DOWN = 10.0, 10.0
#: largest proximal weight
PROXIMAL_MAX = 1e4
#: largest penalty of the elastic QP before the linearized constraints are declared infeasible
NU_MAX = 1e8
#: QP solves of one iteration (the first and up to three with a larger delta)
ATTEMPTS = 4
#: relative decrease of the linearized violation below which an elastic QP has not helped
NO_DECREASE = 1 - 1e-6


@dataclass
class Iterate:
    """What one iteration hands to the next: the point and multipliers, the penalties, the proximal
    weight (the smallest delta of step 2), the last regularization, the working set and active
    inequality rows of the last QP, and the history so far."""

    y: np.ndarray
    lam_y: np.ndarray
    lam_g: np.ndarray
    nu: np.ndarray
    proximal: float
    delta: float = 0.0
    qp_sides: tuple | None = None
    active: np.ndarray | None = None
    iteration: int = 0
    history: list = field(default_factory=list)

    def result(self, status: str, message: str) -> RawResult:
        raw = RawResult(self.y, status == "converged", status, message, self.iteration)
        raw.multipliers = (self.lam_y, self.lam_g)
        raw.history = self.history
        return raw


@dataclass
class Point:
    """Step 1 at an iterate: f, g, gradient c, Jacobian A, every row's violation, the measures of the
    convergence test, the multipliers' size and the iterate's history row."""

    f: float
    g: np.ndarray
    c: np.ndarray
    A: ca.DM
    viol: np.ndarray
    primal: float
    dual: float
    complementarity: float
    lam_size: float
    dual_scale: float
    row: dict


@dataclass
class Step:
    """Steps 2 and 3: the regularization delta and Hessian H + delta I, the QP's step, multipliers and
    working set, the linearized violation, whether the QP succeeded, its status and iterations, and
    whether the step came from the working-set step alone or from the elastic QP."""

    delta: float
    H: ca.DM
    d: np.ndarray
    mu_y: np.ndarray
    mu_g: np.ndarray
    sides: tuple
    linear_violation: np.ndarray
    ok: bool
    qp_status: str
    qp_iterations: int
    working_set_used: bool
    elastic: bool

    @property
    def working(self) -> np.ndarray:
        """The rows of the QP's working set."""
        return self.sides[0] != 0


def complementarity(values, lam, bounds) -> float:
    """The largest product of a multiplier and the distance of its value to the bound it belongs to (a
    negative multiplier to the lower bound, a positive one to the upper); infinite for a multiplier of
    an infinite bound."""
    lower, upper = bounds
    with np.errstate(invalid="ignore"):
        gap = np.where(lam < 0, values - lower, np.where(lam > 0, upper - values, 0.0))
        products = np.where(lam != 0, np.abs(lam) * np.abs(gap), 0.0)
    return float(np.max(np.nan_to_num(products, nan=np.inf), initial=0.0))


class SQP:
    """The iteration of :mod:`dynopt_lite.solvers.sqp` over a :class:`ScaledNLP`."""

    def __init__(self, problem: ScaledNLP, opts: SQPOptions):
        self.p, self.opts = problem, opts
        self.timing = new_timing()
        self.qp = ConicQP(problem, opts, self.timing)
        self.has_inertia = InertiaTest(problem, self.timing)
        self.ws_step = WorkingSetStep(problem, self.timing)

    # -- the parts of one iteration ---------------------------------------------------------------------
    def regularized_hessian(self, y, lam_g, A, working, first_delta):
        """Step 2: :func:`dynopt_lite.solvers.sqp.kkt.regularized_hessian` for this problem."""
        return regularized_hessian(self.p, self.has_inertia, self.opts, y, lam_g, A, working, first_delta)

    def sides(self, mu_y, mu_g, lam_size):
        """The working set of a QP solution (:func:`dynopt_lite.solvers.sqp.qp.sides`)."""
        return sides(self.p, mu_y, mu_g, lam_size)

    def working_set_step(self, H, c, A, g, y, working_set, lam_size):
        """Step 3 by one KKT solve (:class:`dynopt_lite.solvers.sqp.qp.WorkingSetStep`)."""
        return self.ws_step(H, c, A, g, y, working_set, lam_size)

    def solve_qp(self, H, c, A, g, y, lam, nu=None):
        """Step 3 by the QP solver (:class:`dynopt_lite.solvers.sqp.qp.ConicQP`; elastic with ``nu``)."""
        return self.qp(H, c, A, g, y, lam, nu)

    # -- the loop ---------------------------------------------------------------------------------------
    def run(self, y, multipliers=None) -> RawResult:
        """Iterate from the scaled point y (and multipliers (lam_y, lam_g), a warm start) until a test
        of :meth:`stop_test`, :meth:`qp_stop_test` or the line search stops the solve."""
        start = time.perf_counter()
        it = self.start(y, multipliers)
        while True:
            t0, before = time.perf_counter(), dict(self.timing)
            point = self.derivatives(it)  # step 1
            stop = self.stop_test(it, point, start)
            if stop is not None:
                break
            step, solves = self.regularized_qp(it, point)  # steps 2 and 3
            stop = self.qp_stop_test(it, point, step, solves)
            if stop is not None:
                break
            phi, search = self.line_search(it, point, step)  # step 4
            point.row.update(search_fields(search, phi, it.nu, time.perf_counter() - t0, self.timing, before))
            if self.opts.verbose:
                print(verbose_line(point.row, search.alpha), flush=True)
            if search.y is None:
                stop = "line_search_failed", "no step length down to 1e-10 decreased the l1 merit function"
                break
            self.update(it, step, search)  # step 5
        return it.result(*stop)

    def start(self, y, multipliers) -> Iterate:
        """The first iterate: y clipped to its bounds, the given multipliers (else zero), unit penalties."""
        p = self.p
        lby, uby = p.bounds[:2]
        lam_y, lam_g = (
            (np.zeros(p.n), np.zeros(p.m))
            if multipliers is None
            else (np.array(multipliers[0], dtype=float), np.array(multipliers[1], dtype=float))
        )
        return Iterate(np.clip(y, lby, uby), lam_y, lam_g, np.ones(p.m), self.opts.proximal)

    def derivatives(self, it: Iterate) -> Point:
        """Step 1: f, g, c = grad f and A = dg/dy at the iterate, the measures of the convergence test
        and the iterate's history row (appended to the history)."""
        start = time.perf_counter()
        p, y, lam_y, lam_g = self.p, it.y, it.lam_y, it.lam_g
        lby, uby = p.bounds[:2]
        f, g, c, A = p.first(y, p.params)
        f, g, c = float(f), np.ravel(np.array(g)), np.ravel(np.array(c))
        viol = p.violation(g)
        primal = float(max(np.max(viol, initial=0.0), np.max(np.maximum(lby - y, y - uby), initial=0.0)))
        dual = float(np.max(np.abs(c + np.ravel(np.array(ca.mtimes(A.T, ca.DM(lam_g)))) + lam_y), initial=0.0))
        lam_size = max(1.0, float(np.max(np.abs(lam_g), initial=0.0)), float(np.max(np.abs(lam_y), initial=0.0)))
        # IPOPT's scaling of the dual infeasibility: the mean multiplier size over 100, at least 1
        dual_scale = max(1.0, (float(np.sum(np.abs(lam_g))) + float(np.sum(np.abs(lam_y)))) / (p.n + p.m) / 100)
        gap = max(complementarity(g, lam_g, p.bounds[2:]), complementarity(y, lam_y, (lby, uby)))
        row = iterate_row(it.iteration, f, primal, dual, gap, f + float(it.nu @ viol), it.nu)
        it.history.append(row)
        self.timing["derivatives"] += time.perf_counter() - start
        return Point(f, g, c, A, viol, primal, dual, gap, lam_size, dual_scale, row)

    def stop_test(self, it: Iterate, point: Point, start: float):
        """(status, message) if the iterate converged or a limit is reached, else None."""
        o = self.opts
        if point.primal <= o.constr_viol_tol and max(point.dual, point.complementarity) <= o.tol * point.dual_scale:
            return "converged", (
                f"converged in {it.iteration} iterations: primal infeasibility "
                f"{point.primal:.2e}, dual infeasibility {point.dual:.2e}"
            )
        if it.iteration >= o.max_iter:
            return "iteration_limit", f"iteration limit ({o.max_iter}) reached"
        if time.perf_counter() - start > o.max_wall_time:
            return "time_limit", f"wall-time limit ({o.max_wall_time} s) reached"
        return None

    def regularized_qp(self, it: Iterate, point: Point):
        """Steps 2 and 3: (step, QP solves), step None if no delta up to delta_max gives the inertia.

        delta starts at the larger of a third of the last one and the proximal weight; the working set
        of the inertia test is the last QP's (at the first iteration: the equality rows and the rows
        whose starting multiplier exceeds 1e-8 of the multipliers' size). If the QP's working set
        differs from it and lacks the inertia, delta is raised tenfold and the QP solved on the new
        working set (a working-set step without the inertia is replaced by the QP solver at the same
        delta); so is it if the step has negative curvature, which nearly dependent rows can hide from
        the inertia test. At most ``ATTEMPTS`` solves."""
        o = self.opts
        working = self.first_working_set(it, point.lam_size)
        first = 0.0 if it.delta == 0.0 else max(o.delta_min, it.delta / 3)
        if it.proximal >= o.delta_min:
            first = max(first, it.proximal)
        sides_try = it.qp_sides
        for attempt in range(ATTEMPTS):
            last = attempt == ATTEMPTS - 1
            delta, H = self.regularized_hessian(it.y, it.lam_g, point.A, working, first)
            if delta is None:
                return None, attempt + 1
            step = self.subproblem(it, point, delta, H, working, sides_try)
            it.delta = step.delta
            if step.ok and not last and np.any(step.d) and curvature(step.H, step.d) <= 0:
                first = max(o.delta_min, 10 * step.delta)  # negative curvature the inertia test missed
                continue
            if (
                not step.ok
                or np.array_equal(step.working, working)
                or last
                or self.has_inertia(self.p.kkt(step.H, point.A, working_weights(step.working)))
            ):
                return step, attempt + 1
            if step.working_set_used:  # a working set without the inertia: the QP solver, same delta
                sides_try, first = None, step.delta
            else:
                sides_try, working, first = step.sides, step.working, max(o.delta_min, 10 * step.delta)

    def first_working_set(self, it: Iterate, lam_size: float) -> np.ndarray:
        """The rows of the inertia test's working set at the start of an iteration."""
        p = self.p
        if it.qp_sides is not None:
            return it.qp_sides[0] != 0
        working = np.zeros(p.m, dtype=bool)
        working[p.equality] = True
        working[p.inequality] = np.abs(it.lam_g[p.inequality]) > 1e-8 * lam_size
        return working

    def subproblem(self, it: Iterate, point: Point, delta, H, working, sides_try) -> Step:
        """Step 3 at one delta: the working-set step on ``sides_try`` if it gives the QP's solution; else
        the QP solver (delta raised while it fails, then the elastic QP), its point polished by the
        working-set step on its own working set (multipliers of linearly dependent active rows near
        their minimum-norm values, where an interior-point QP solver drifts along their ray)."""
        p, o = self.p, self.opts
        data = (point.c, point.A, point.g, it.y)
        if o.working_set_step and sides_try is not None:
            found = self.working_set_step(H, *data, sides_try, point.lam_size)
            if found is not None:
                d, mu_y, mu_g, working_set = found
                return Step(delta, H, d, mu_y, mu_g, working_set, np.zeros(p.m), True, "working_set", 0, True, False)
        delta, H, solution = self.qp_with_larger_delta(it, point, delta, H, working)
        elastic = not solution.ok
        if elastic:
            solution = self.elastic_qp(it, point, H)
        d, mu_y, mu_g, linear_violation, ok, status, iterations = solution
        working_set = self.sides(mu_y, mu_g, point.lam_size)
        if ok and not elastic and o.working_set_step:
            polished = self.working_set_step(H, *data, working_set, point.lam_size)
            if polished is not None:
                d, mu_y, mu_g, working_set = polished
                status += ", polished"
        return Step(delta, H, d, mu_y, mu_g, working_set, linear_violation, ok, status, iterations, False, elastic)

    def qp_with_larger_delta(self, it: Iterate, point: Point, delta, H, working):
        """The QP solver's answer, with delta raised a hundredfold (at least to 1e-2) while it fails, at
        most three times; the proximal weight then becomes at least 10 delta, so that the next
        iteration starts from that delta. Returns (delta, H, solution)."""
        data = (point.c, point.A, point.g, it.y)
        solution = self.solve_qp(H, *data, (it.lam_y, it.lam_g))
        retries = 0
        while not solution.ok and retries < 3:  # a QP nonconvex off the working set: larger deltas
            delta_up, H_up = self.regularized_hessian(it.y, it.lam_g, point.A, working, max(1e-2, 100 * delta))
            if delta_up is None:
                break
            delta, H, retries = delta_up, H_up, retries + 1
            solution = self.solve_qp(H, *data, (it.lam_y, it.lam_g))
        if retries:
            it.proximal = max(it.proximal, delta * PROXIMAL_DOWN)
        return delta, H, solution

    def elastic_qp(self, it: Iterate, point: Point, H):
        """The elastic QP, its penalties (``it.nu``) raised tenfold up to NU_MAX while its step does not
        decrease the linearized violation."""
        while True:
            solution = self.solve_qp(H, point.c, point.A, point.g, it.y, (it.lam_y, it.lam_g), it.nu)
            if not solution.ok or np.sum(solution.linear_violation) < NO_DECREASE * np.sum(point.viol):
                return solution
            if np.max(it.nu) >= NU_MAX:
                return solution
            it.nu = 10 * it.nu

    def qp_stop_test(self, it: Iterate, point: Point, step: Step | None, solves: int):
        """Record steps 2 and 3 in the iterate's row; (status, message) if no step can be taken."""
        if step is None:
            return "regularization_failed", (
                "no Hessian regularization up to delta_max gave the KKT matrix the inertia of a convex QP"
            )
        now_active = step.working[self.p.inequality]
        point.row.update(qp_fields(step, solves, now_active, it.active))
        it.active = now_active
        if not step.ok:
            return (
                "qp_failed",
                f"the QP solver {self.opts.qpsol} found no step, even in elastic mode ({step.qp_status})",
            )
        no_decrease = np.sum(step.linear_violation) >= NO_DECREASE * np.sum(point.viol)
        if step.elastic and no_decrease and point.primal > self.opts.constr_viol_tol:
            return "infeasible", (
                "the linearized constraints are infeasible and the elastic QP does not decrease their "
                "violation: a local minimum of the constraint violation"
            )
        return None

    def line_search(self, it: Iterate, point: Point, step: Step):
        """Step 4: the penalties for the step (``it.nu``), the merit value phi at the iterate and the
        Armijo search along the step, with one second-order correction after a failed full step (whose
        QP or working-set solve counts as that part's time, not the line search's)."""
        o = self.opts
        start, qp_before, ws_before = time.perf_counter(), self.timing["qp"], self.timing["working_set"]
        decrease = point.viol - step.linear_violation
        it.nu = penalties(it.nu, step.mu_g, step.elastic, point.c, step.d, step.H, decrease)
        phi = point.f + float(it.nu @ point.viol)
        slope = float(point.c @ step.d) - float(it.nu @ decrease)
        correct = None
        if o.second_order_correction:
            ws_step = self.ws_step if o.working_set_step else None

            def correct(g_full):
                args = (step.H, point.c, point.A, step.d, g_full, it.y, step, it.nu, point.lam_size)
                return second_order_correction(self.qp, ws_step, *args)

        search = armijo_search(self.p, it.y, step.d, it.nu, phi, slope, correct)
        solves = (self.timing["qp"] - qp_before) + (self.timing["working_set"] - ws_before)
        self.timing["line_search"] += time.perf_counter() - start - solves
        return phi, search

    def update(self, it: Iterate, step: Step, search) -> None:
        """Step 5: y <- y + alpha d (or the corrected point), lam <- lam + alpha (mu - lam), the working
        set of the accepted QP kept for the next iteration, and the proximal weight: larger after a
        cut step (the QP model was trusted too far), smaller after a full one, until it falls below
        delta_min and the plain SQP step remains."""
        mu_y, mu_g, working_set = step.mu_y, step.mu_g, step.sides
        if search.correction is not None:
            _, mu_y, mu_g, working_set = search.correction
        alpha = search.alpha
        it.y, it.qp_sides = search.y, working_set
        if alpha < 0.25:
            it.proximal = min(PROXIMAL_MAX, max(it.proximal, self.opts.delta_min) * PROXIMAL_UP)
        elif alpha == 1.0:
            it.proximal /= PROXIMAL_DOWN
        it.lam_y = it.lam_y + alpha * (mu_y - it.lam_y)
        it.lam_g = it.lam_g + alpha * (mu_g - it.lam_g)
        it.iteration += 1
