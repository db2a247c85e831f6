"""SciPy path: ``trust-constr`` with exact sparse derivatives, or dense ``SLSQP``.

Values, sparse Jacobians and exact sparse Hessians of the Lagrangian come from one of the derivative
engines of :mod:`dynopt_lite.derivatives`, chosen by the library's solver option ``derivatives``:
``"compiled"`` (default; CasADi functions of the traced formulation code) or ``"complex-step"`` (NumPy
evaluation, coloured complex steps and differences of those exact gradients: the readable engine). SLSQP is dense (memory n^2, work n^3 per iteration): it warns above
about a thousand variables.
"""
from __future__ import annotations

import inspect
import math
import time
import warnings
from contextlib import nullcontext

import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, NonlinearConstraint, minimize

from ..validation import check_choice, check_keys
from . import RawResult
from .augmented_system import using_projections

SLSQP_WARN_SIZE = 1000
#: the library's own option of the SciPy path (not SciPy's): stop after this many seconds of wall time
#: (checked once per iteration), status ``"time_limit"``; IPOPT's counterpart is ``ipopt.max_wall_time``
TIME_LIMIT_OPTION = "max_wall_time"
#: the library's option of the SciPy path choosing the derivative engine (:data:`dynopt_lite.nlp.DERIVATIVES`):
#: "compiled" (default: CasADi functions of the traced formulation) or "complex-step" (the NumPy engine)
DERIVATIVES_OPTION = "derivatives"
DEFAULT_DERIVATIVES = "compiled"
#: arguments of SciPy's method functions that ``minimize`` passes itself (not through ``options``)
_MINIMIZE_ARGUMENTS = {"fun", "func", "x0", "args", "jac", "grad", "hess", "hessp", "bounds", "constraints",
                       "callback"}


def solver_options(solver: str) -> tuple[str, ...] | None:
    """The names ``scipy.optimize.minimize(method=solver, options=...)`` accepts, read from the
    signature of the installed SciPy's method function (None if that private function moved)."""
    try:
        if solver == "slsqp":
            from scipy.optimize._slsqp_py import _minimize_slsqp as method
        else:
            from scipy.optimize._trustregion_constr.minimize_trustregion_constr import (
                _minimize_trustregion_constr as method)
    except ImportError:
        return None
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return tuple(p.name for p in inspect.signature(method).parameters.values()
                 if p.kind in kinds and p.name not in _MINIMIZE_ARGUMENTS)


def check_options(solver: str, options) -> None:
    """Raise a ValueError naming an option that SciPy's ``solver`` does not take (trust-constr would
    raise a bare TypeError, SLSQP would ignore it with a warning), with the allowed names
    (SciPy's, plus the library's ``max_wall_time`` and ``derivatives``)."""
    allowed = solver_options(solver)
    if allowed is not None:
        check_keys("solver option", options, sorted(allowed) + [TIME_LIMIT_OPTION, DERIVATIVES_OPTION],
                   f" for SciPy's {solver}")
    if DERIVATIVES_OPTION in options:
        from ..nlp import DERIVATIVES
        check_choice(f"solver option {DERIVATIVES_OPTION} (the SciPy path's derivative engine)",
                     options[DERIVATIVES_OPTION], DERIVATIVES)
    if TIME_LIMIT_OPTION in options:
        limit = options[TIME_LIMIT_OPTION]
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not math.isfinite(limit) or limit <= 0:
            raise ValueError(f"solver option {TIME_LIMIT_OPTION} (seconds of wall time) must be a finite number "
                             f"> 0; got {limit!r}")


class _Clock:
    """A SciPy callback that stops the solve (StopIteration) once ``limit`` seconds have passed."""

    def __init__(self, limit):
        self.limit, self.start, self.expired = limit, time.perf_counter(), False

    def __call__(self, intermediate_result):
        if self.limit is not None and time.perf_counter() - self.start > self.limit:
            self.expired = True
            raise StopIteration


def minimize_within(options: dict, **arguments):
    """``scipy.optimize.minimize(**arguments, options=...)`` with the library's ``max_wall_time``
    taken out of ``options``; returns ``(result, timeout)``, where ``timeout`` is a RawResult with
    status ``"time_limit"`` when the clock stopped the solve, else None. Used by this module and by
    the conventional formulation's SciPy path."""
    options = dict(options)
    clock = _Clock(options.pop(TIME_LIMIT_OPTION, None))
    # the derivative engine is the caller's choice (solve below; the conventional formulation's
    # gradients come from its sensitivity analysis): not SciPy's option
    options.pop(DERIVATIVES_OPTION, None)
    result = minimize(**arguments, options=options, callback=clock)
    timeout = None
    if clock.expired:
        timeout = RawResult(result.x, False, "time_limit", f"stopped after {clock.limit:g} s of wall time "
                            f"({TIME_LIMIT_OPTION})", int(result.nit))
    return result, timeout


def solve(nlp, solver: str, y0, options: dict, verbose: bool = False) -> RawResult:
    """Solve the scaled NLP with scipy.optimize.minimize."""
    check_options(solver, options)
    options = dict(options)
    numeric = nlp.numeric(options.pop(DERIVATIVES_OPTION, DEFAULT_DERIVATIVES))
    lby, uby, lbg, ubg = nlp.scaled_bounds()
    bounds = Bounds(lby, uby)
    if solver == "slsqp":
        if nlp.n_z > SLSQP_WARN_SIZE:
            warnings.warn(f"SLSQP is dense: {nlp.n_z} variables means O(n^2) memory and O(n^3) work per "
                          "iteration; use solver='trust-constr' or the casadi backend", stacklevel=3)
        equality = lbg == ubg
        constraints = []
        for rows in (np.flatnonzero(equality), np.flatnonzero(~equality)):
            if rows.size:
                constraints.append(NonlinearConstraint(
                    lambda y, rows=rows: numeric.constraints(y)[rows], lbg[rows], ubg[rows],
                    jac=lambda y, rows=rows: numeric.constraint_jacobian(y)[rows].toarray()))
        opts = {"maxiter": 1000, "ftol": 1e-10, "disp": verbose}
        opts.update(options)
        result, timeout = minimize_within(opts, fun=numeric.cost, x0=y0, jac=numeric.cost_gradient,
                                          bounds=bounds, constraints=constraints, method="SLSQP")
        if timeout is not None:
            return timeout
        return RawResult(result.x, bool(result.success), _slsqp_status(result), str(result.message),
                         int(result.nit))
    zero = sp.csr_matrix((nlp.n_z, nlp.n_z))
    cost_hess = ((lambda y: zero) if nlp.cost_is_linear
                 else (lambda y: numeric.lagrangian_hessian(y, 1.0, np.zeros(nlp.n_g))))
    constraint = NonlinearConstraint(numeric.constraints, lbg, ubg, jac=numeric.constraint_jacobian,
                                     hess=lambda y, v: numeric.lagrangian_hessian(y, 0.0, v))
    opts = {"maxiter": 3000, "gtol": 1e-8, "xtol": 1e-12, "verbose": 2 if verbose else 0}
    opts.update(options)
    # SciPy's own factorization of the augmented system only if asked for by name (factorization_method);
    # by default the library's AMD-ordered quasi-definite one (see augmented_system)
    projections = nullcontext() if "factorization_method" in opts else using_projections()
    with warnings.catch_warnings(), projections:
        warnings.filterwarnings("ignore", message="delta_grad == 0.0")
        warnings.filterwarnings("ignore", message="Singular Jacobian")
        result, timeout = minimize_within(opts, fun=numeric.cost, x0=y0, jac=numeric.cost_gradient,
                                          hess=cost_hess, bounds=bounds, constraints=[constraint],
                                          method="trust-constr")
    if timeout is not None:
        return timeout
    success = result.status in (1, 2) and result.constr_violation < 1e-6
    status = {0: "iteration_limit", 1: "converged_gradient", 2: "converged_step", 3: "callback_stop"}.get(
        result.status, str(result.status))
    if result.status in (1, 2) and not success:
        status = "infeasible"
    return RawResult(result.x, success, status, str(result.message), int(result.nit))


def _slsqp_status(result) -> str:
    return {0: "converged", 1: "function_evaluation_limit", 2: "too_many_constraints",
            3: "iteration_limit_in_line_search", 4: "inequality_constraints_incompatible",
            5: "singular_matrix_in_lsq", 6: "singular_matrix_c", 7: "rank_deficient_equality",
            8: "positive_directional_derivative", 9: "iteration_limit"}.get(result.status, str(result.status))
