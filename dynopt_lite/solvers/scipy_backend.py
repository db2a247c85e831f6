"""SciPy path: ``trust-constr`` with exact sparse derivatives, or dense ``SLSQP``.

Values and derivatives come from the NLP's :meth:`~dynopt_lite.nlp.NLP.numeric` evaluation. For the
simultaneous formulations: sparse Jacobians and exact sparse Hessians of the Lagrangian from one of the
derivative engines of :mod:`dynopt_lite.derivatives`, chosen by the library's solver option
``derivatives``: ``"compiled"`` (default; CasADi functions of the traced formulation code) or
``"complex-step"`` (NumPy evaluation, coloured complex steps and differences of those exact gradients:
the readable engine). For the conventional formulation: the design sensitivity analysis. An NLP without
exact Hessians (``exact_hessian`` False) gets trust-constr with BFGS updates, whose interior point stops
on its ``gtol`` test while the barrier parameter is still large unless the barrier starts small:
:data:`QUASI_NEWTON_OPTIONS`. SLSQP is dense (memory n^2, work n^3 per iteration): it warns above about a
thousand variables.
"""

from __future__ import annotations

import inspect
import math
import time
import warnings
from contextlib import nullcontext
from importlib import import_module
from typing import ClassVar

import numpy as np
import scipy.sparse as sp
from scipy.optimize import BFGS, Bounds, NonlinearConstraint, minimize

from ..callers import outside_stacklevel
from ..feasibility import FEASIBILITY_TOLERANCE
from ..validation import check_choice, check_keys
from .augmented_system import using_projections
from .base import Built, RawResult, Solver, WarmStart
from .blas import blas_threads

SLSQP_WARN_SIZE = 1000
#: trust-constr defaults with quasi-Newton (BFGS) Hessians: the barrier starts at the final tolerance
#: and the gradient test is tight, so the interior point does not stop while the barrier is large
QUASI_NEWTON_OPTIONS = {"gtol": 1e-12, "initial_barrier_parameter": 1e-8, "initial_barrier_tolerance": 1e-8}
#: the library's own option of the SciPy path (not SciPy's): stop after this many seconds of wall time
#: (checked once per iteration), status ``"time_limit"``; IPOPT's counterpart is ``ipopt.max_wall_time``
TIME_LIMIT_OPTION = "max_wall_time"
#: the library's option of the SciPy path choosing the derivative engine (:data:`dynopt_lite.nlp.DERIVATIVES`):
#: "compiled" (default: CasADi functions of the traced formulation) or "complex-step" (the NumPy engine)
DERIVATIVES_OPTION = "derivatives"
DEFAULT_DERIVATIVES = "compiled"
#: the library's option of the SciPy path limiting the BLAS threads during the solve (an int >= 1, or
#: None for the BLAS library's own count). SLSQP's dense linear algebra works on small matrices, where
#: OpenBLAS threads cost more than they give, and far more once the threads outnumber the free cores
#: (``pytest -n 2``, a parameter sweep, a busy laptop): its default is one thread. The numbers do not
#: depend on the count (the solve is the same with 1, 2 or 4 threads); benchmarks/README.md measures it.
BLAS_THREADS_OPTION = "blas_threads"
#: arguments of SciPy's method functions that ``minimize`` passes itself (not through ``options``)
_MINIMIZE_ARGUMENTS = {"fun", "func", "x0", "args", "jac", "grad", "hess", "hessp", "bounds", "constraints", "callback"}


def solver_options(solver: str) -> tuple[str, ...] | None:
    """The names ``scipy.optimize.minimize(method=solver, options=...)`` accepts, read from the
    signature of the installed SciPy's method function (None if that private function moved)."""
    module, function = METHOD_FUNCTIONS[solver]
    try:
        method = getattr(import_module(module), function)
    except (ImportError, AttributeError):
        return None
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return tuple(
        p.name
        for p in inspect.signature(method).parameters.values()
        if p.kind in kinds and p.name not in _MINIMIZE_ARGUMENTS
    )


#: the function behind each method of ``scipy.optimize.minimize`` (module, name): its signature
#: lists the method's options
METHOD_FUNCTIONS = {
    "slsqp": ("scipy.optimize._slsqp_py", "_minimize_slsqp"),
    "trust-constr": (
        "scipy.optimize._trustregion_constr.minimize_trustregion_constr",
        "_minimize_trustregion_constr",
    ),
}


def check_options(solver: str, options) -> None:
    """Raise a ValueError naming an option that SciPy's ``solver`` does not take (trust-constr would
    raise a bare TypeError, SLSQP would ignore it with a warning), with the allowed names
    (SciPy's, plus the library's ``max_wall_time``, ``derivatives`` and ``blas_threads``)."""
    allowed = solver_options(solver)
    if allowed is not None:
        check_keys(
            "solver option",
            options,
            sorted(allowed) + [TIME_LIMIT_OPTION, DERIVATIVES_OPTION, BLAS_THREADS_OPTION],
            f" for SciPy's {solver}",
        )
    if DERIVATIVES_OPTION in options:
        from ..nlp import DERIVATIVES

        check_choice(
            f"solver option {DERIVATIVES_OPTION} (the SciPy path's derivative engine)",
            options[DERIVATIVES_OPTION],
            DERIVATIVES,
        )
    threads = options.get(BLAS_THREADS_OPTION)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ValueError(
            f"solver option {BLAS_THREADS_OPTION} (BLAS threads during the solve) must be an int >= 1 or None; "
            f"got {threads!r}"
        )
    if TIME_LIMIT_OPTION in options:
        limit = options[TIME_LIMIT_OPTION]
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not math.isfinite(limit) or limit <= 0:
            raise ValueError(
                f"solver option {TIME_LIMIT_OPTION} (seconds of wall time) must be a finite number > 0; got {limit!r}"
            )


class _Clock:
    """A SciPy callback that stops the solve (StopIteration) once ``limit`` seconds have passed,
    after handing each iterate to ``recorder`` (if given)."""

    def __init__(self, limit, recorder=None):
        self.limit, self.start, self.expired, self.recorder = limit, time.perf_counter(), False, recorder

    def __call__(self, intermediate_result):
        if self.recorder is not None:
            self.recorder(intermediate_result)
        if self.limit is not None and time.perf_counter() - self.start > self.limit:
            self.expired = True
            raise StopIteration


def minimize_within(options: dict, recorder=None, **arguments):
    """``scipy.optimize.minimize(**arguments, options=...)`` with the library's ``max_wall_time`` and
    ``blas_threads`` taken out of ``options`` (at most ``blas_threads`` BLAS threads during the solve
    when it is given); returns ``(result, timeout)``, where ``timeout`` is a RawResult with
    status ``"time_limit"`` when the clock stopped the solve, else None. ``recorder`` (optional) gets
    every iterate (SciPy's ``intermediate_result``)."""
    options = dict(options)
    clock = _Clock(options.pop(TIME_LIMIT_OPTION, None), recorder)
    # the derivative engine is the caller's choice (solve below; the conventional formulation's
    # gradients come from its sensitivity analysis): not SciPy's option
    options.pop(DERIVATIVES_OPTION, None)
    threads = options.pop(BLAS_THREADS_OPTION, None)
    with blas_threads(threads):
        result = minimize(**arguments, options=options, callback=clock)
    timeout = None
    if clock.expired:
        timeout = RawResult(
            result.x,
            False,
            "time_limit",
            f"stopped after {clock.limit:g} s of wall time ({TIME_LIMIT_OPTION})",
            int(result.nit),
        )
    return result, timeout


class SciPySolver(Solver):
    """A method of ``scipy.optimize.minimize`` over the NLP's numeric evaluation
    (:meth:`dynopt_lite.nlp.NLP.numeric`, derivative engine by the option ``derivatives``). Its
    runs count and time the evaluations (``stats[<name>_calls]``, ``timings[<name>_s]`` for
    ``cost``, ``constraints``, ``cost_gradient``, ``constraint_jacobian``, ``lagrangian_hessian``)."""

    backend = "scipy"
    method: ClassVar[str] = ""

    @classmethod
    def check_options(cls, options: dict) -> None:
        check_options(cls.name, options)

    def build(self, nlp) -> SciPyBuilt:
        return SciPyBuilt(self, nlp)

    def minimize(self, nlp, numeric, y0, options: dict) -> RawResult:
        """One solve from ``y0`` with the evaluation ``numeric`` and the options left for SciPy."""
        raise NotImplementedError


class SciPyBuilt(Built):
    """A SciPy method over one NLP: the numeric evaluation is made once (kept by the NLP)."""

    def __init__(self, solver: SciPySolver, nlp):
        super().__init__(solver, nlp)
        self.options = dict(solver.options)
        engine = self.options.pop(DERIVATIVES_OPTION, None)
        # the simultaneous formulations' default engine; an NLP without exact Hessians (the conventional
        # formulation) has gradients of its own and takes an engine only to refuse it
        if engine is None and nlp.exact_hessian:
            engine = DEFAULT_DERIVATIVES
        self.engine = engine

    def run(self, y0, warm: WarmStart | None = None, nlp=None) -> RawResult:
        nlp = nlp or self.nlp
        counted = CountedEvaluation(nlp.numeric(self.engine))
        raw = self.timed(lambda: self.solver.minimize(nlp, counted, y0, self.options))
        raw.stats.update({f"{name}_calls": calls for name, (calls, _) in counted.totals.items()})
        raw.timings.update({f"{name}_s": seconds for name, (_, seconds) in counted.totals.items()})
        return raw


class CountedEvaluation:
    """A numeric evaluation whose methods :data:`EVALUATIONS` count their calls and add up their
    time (``totals``: name -> [calls, seconds])."""

    def __init__(self, numeric):
        self.numeric = numeric
        self.totals = {name: [0, 0.0] for name in EVALUATIONS}
        for name in EVALUATIONS:
            if hasattr(numeric, name):
                setattr(self, name, self._counted(name, getattr(numeric, name)))

    def _counted(self, name, method):
        totals = self.totals[name]

        def counted(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                totals[0] += 1
                totals[1] += time.perf_counter() - start

        return counted


#: the evaluations of the SciPy path that a run counts and times
EVALUATIONS = ("cost", "constraints", "cost_gradient", "constraint_jacobian", "lagrangian_hessian")


class SLSQP(SciPySolver):
    """SciPy's dense SQP ``SLSQP`` (BFGS Hessian): for few variables; warns above
    :data:`SLSQP_WARN_SIZE`."""

    name = method = "slsqp"
    summary = "SciPy's dense SLSQP (few variables: the conventional formulation, small grids)"

    def minimize(self, nlp, numeric, y0, options: dict) -> RawResult:
        lby, uby, lbg, ubg = nlp.scaled_bounds()
        bounds = Bounds(lby, uby)
        verbose = self.verbose
        if nlp.n_z > SLSQP_WARN_SIZE:
            warnings.warn(
                f"SLSQP is dense: {nlp.n_z} variables means O(n^2) memory and O(n^3) work per "
                "iteration; use solver='trust-constr' or the casadi backend",
                stacklevel=outside_stacklevel(),
            )
        equality = lbg == ubg
        constraints = []
        for rows in (np.flatnonzero(equality), np.flatnonzero(~equality)):
            if rows.size:
                constraints.append(
                    NonlinearConstraint(
                        lambda y, rows=rows: numeric.constraints(y)[rows],
                        lbg[rows],
                        ubg[rows],
                        jac=lambda y, rows=rows: numeric.constraint_jacobian(y)[rows].toarray(),
                    )
                )
        opts = {"maxiter": 1000, "ftol": 1e-10, "disp": verbose, BLAS_THREADS_OPTION: 1}
        opts.update(options)
        history = History(numeric.cost, numeric.constraints, (lby, uby, lbg, ubg), y0)
        result, timeout = minimize_within(
            opts,
            recorder=history,
            fun=numeric.cost,
            x0=y0,
            jac=numeric.cost_gradient,
            bounds=bounds,
            constraints=constraints,
            method="SLSQP",
        )
        if timeout is not None:
            return timeout
        raw = RawResult(
            result.x,
            bool(result.success),
            _slsqp_status(result),
            str(result.message),
            int(result.nit),
            history=history.records,
        )
        raw.multipliers = slsqp_multipliers(
            result, numeric.cost_gradient, numeric.constraint_jacobian, (lby, uby, lbg, ubg)
        )
        return raw


class TrustConstr(SciPySolver):
    """SciPy's ``trust-constr`` (interior point, trust-region SQP steps) with exact sparse Lagrangian
    Hessians where the NLP has them, BFGS updates and :data:`QUASI_NEWTON_OPTIONS` otherwise."""

    name = method = "trust-constr"
    summary = "SciPy's trust-constr with exact sparse derivatives (default on SciPy)"

    def minimize(self, nlp, numeric, y0, options: dict) -> RawResult:
        lby, uby, lbg, ubg = nlp.scaled_bounds()
        bounds = Bounds(lby, uby)
        verbose = self.verbose
        opts = {"maxiter": 3000, "gtol": 1e-8, "xtol": 1e-12, "verbose": 2 if verbose else 0}
        if nlp.exact_hessian:
            zero = sp.csr_matrix((nlp.n_z, nlp.n_z))
            cost_hess = (
                (lambda y: zero)
                if nlp.cost_is_linear
                else (lambda y: numeric.lagrangian_hessian(y, 1.0, np.zeros(nlp.n_g)))
            )
            constraint_hess = lambda y, v: numeric.lagrangian_hessian(y, 0.0, v)  # noqa: E731
        else:
            cost_hess, constraint_hess = BFGS(), BFGS()
            opts.update(QUASI_NEWTON_OPTIONS)
        constraint = NonlinearConstraint(
            numeric.constraints, lbg, ubg, jac=numeric.constraint_jacobian, hess=constraint_hess
        )
        opts.update(options)
        # SciPy's own factorization of the augmented system only if asked for by name (factorization_method);
        # by default the library's AMD-ordered quasi-definite one (see augmented_system)
        projections = nullcontext() if "factorization_method" in opts else using_projections()
        with warnings.catch_warnings(), projections as augmented:
            warnings.filterwarnings("ignore", message="delta_grad == 0.0")
            warnings.filterwarnings("ignore", message="Singular Jacobian")
            history = History(
                numeric.cost,
                numeric.constraints,
                (lby, uby, lbg, ubg),
                y0,
                start={
                    "dual_infeasibility": float(np.max(np.abs(numeric.cost_gradient(y0)))),
                    "barrier_parameter": opts.get("initial_barrier_parameter", 0.1),
                    "trust_radius": opts.get("initial_tr_radius", 1.0),
                },
            )
            result, timeout = minimize_within(
                opts,
                recorder=history,
                fun=numeric.cost,
                x0=y0,
                jac=numeric.cost_gradient,
                hess=cost_hess,
                bounds=bounds,
                constraints=[constraint],
                method="trust-constr",
            )
        record = _augmented_record(augmented)
        if timeout is not None:
            timeout.timings, timeout.stats = record
            return timeout
        success = result.status in (1, 2) and result.constr_violation < FEASIBILITY_TOLERANCE
        status = {0: "iteration_limit", 1: "converged_gradient", 2: "converged_step", 3: "callback_stop"}.get(
            result.status, str(result.status)
        )
        if result.status in (1, 2) and not success:
            status = "infeasible"
        return RawResult(
            result.x,
            success,
            status,
            str(result.message),
            int(result.nit),
            multipliers=trust_constr_multipliers(result),
            history=history.records,
            timings=record[0],
            stats=record[1],
        )


def _augmented_record(projections) -> tuple[dict, dict]:
    """(timings, stats) of the library's augmented-system factorizations of one trust-constr run
    (empty with SciPy's own): seconds in the factorizations and in the solves, their numbers and the
    pivoted fallbacks (:class:`dynopt_lite.solvers.augmented_system.Projections`)."""
    if projections is None:
        return {}, {}
    timings = {f"{name}_s": seconds for name, seconds in projections.seconds.items()}
    stats = {"factorizations": projections.factorizations, "augmented_solves_calls": projections.solves}
    return timings, {**stats, **projections.counts}


def solve(nlp, solver: str, y0, options: dict, verbose: bool = False) -> RawResult:
    """Build and run the SciPy-backend solver ``solver`` over the scaled NLP from ``y0``."""
    from .registry import solver_class

    return solver_class(solver, "scipy")(options, verbose).build(nlp).run(y0)


class History:
    """A SciPy callback recording one entry per iterate (RawResult.history), entry 0 the start.

    Every entry has the objective and the primal infeasibility (largest bound or constraint violation)
    of the scaled NLP, evaluated by ``cost`` and ``constraints`` at the iterate; trust-constr's
    entries add its dual infeasibility (``optimality``, the largest entry of the gradient of the
    Lagrangian), barrier parameter and trust radius. ``start`` holds extra keys of entry 0.
    """

    def __init__(self, cost, constraints, scaled_bounds, y0, start=None):
        self.cost, self.constraints, self.bounds = cost, constraints, scaled_bounds
        self.records = []
        self.add(np.asarray(y0, dtype=float), dict(start or {}))

    def add(self, y, extra):
        lby, uby, lbg, ubg = self.bounds
        g = self.constraints(y)
        primal = max(
            np.max(lbg - g, initial=0.0),
            np.max(g - ubg, initial=0.0),
            np.max(lby - y, initial=0.0),
            np.max(y - uby, initial=0.0),
        )
        self.records.append(
            {
                "iteration": len(self.records),
                "objective": float(self.cost(y)),
                "primal_infeasibility": float(primal),
                **extra,
            }
        )

    def __call__(self, intermediate_result):
        extra = {}
        for source, key in (
            ("optimality", "dual_infeasibility"),
            ("barrier_parameter", "barrier_parameter"),
            ("tr_radius", "trust_radius"),
        ):
            if source in intermediate_result:
                extra[key] = float(intermediate_result[source])
        self.add(np.asarray(intermediate_result.x, dtype=float), extra)


def trust_constr_multipliers(result):
    """(lam_y, lam_g) from trust-constr's ``v``: the constraint's multipliers, then the bounds' (SciPy
    puts bounds last); its Lagrangian is f + v . c, CasADi's convention."""
    v = getattr(result, "v", None)
    if v is None or len(v) != 2:
        return None
    return np.asarray(v[1], dtype=float).ravel(), np.asarray(v[0], dtype=float).ravel()


def slsqp_multipliers(result, cost_gradient, constraint_jacobian, scaled_bounds, active_tolerance=1e-9):
    """(lam_y, lam_g) from SLSQP's ``multipliers`` (SciPy >= 1.15; None before).

    SLSQP's rows are the equality rows, then the inequality rows split by ``minimize`` into
    g - lb >= 0 (rows with a finite lower bound) and ub - g >= 0 (finite upper bound), with the
    Lagrangian f - m . c: so lam = -m on equality and lower rows and +m on upper rows. SLSQP does not
    return bound multipliers: they are the remaining gradient of the Lagrangian, -(grad f + J^T lam),
    on variables at a bound (within ``active_tolerance``) and 0 elsewhere."""
    m = getattr(result, "multipliers", None)
    if m is None:
        return None
    lby, uby, lbg, ubg = scaled_bounds
    m = np.asarray(m, dtype=float).ravel()
    equality = np.flatnonzero(lbg == ubg)
    inequality = np.flatnonzero(lbg != ubg)
    lower = inequality[np.isfinite(lbg[inequality])]
    upper = inequality[np.isfinite(ubg[inequality])]
    if m.size != equality.size + lower.size + upper.size:
        return None
    lam_g = np.zeros(lbg.size)
    lam_g[equality] = -m[: equality.size]
    lam_g[lower] -= m[equality.size : equality.size + lower.size]
    lam_g[upper] += m[equality.size + lower.size :]
    y = np.asarray(result.x, dtype=float)
    residual = cost_gradient(y) + np.asarray(constraint_jacobian(y).T @ lam_g).ravel()
    at_bound = (y - lby <= active_tolerance * np.maximum(1.0, np.abs(lby))) | (
        uby - y <= active_tolerance * np.maximum(1.0, np.abs(uby))
    )
    lam_y = np.where(at_bound, -residual, 0.0)
    return lam_y, lam_g


def _slsqp_status(result) -> str:
    return {
        0: "converged",
        1: "function_evaluation_limit",
        2: "too_many_constraints",
        3: "iteration_limit_in_line_search",
        4: "inequality_constraints_incompatible",
        5: "singular_matrix_in_lsq",
        6: "singular_matrix_c",
        7: "rank_deficient_equality",
        8: "positive_directional_derivative",
        9: "iteration_limit",
    }.get(result.status, str(result.status))
