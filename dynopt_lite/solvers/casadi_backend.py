"""CasADi path: the NLP built symbolically once and solved by IPOPT or sqpmethod (+ qrqp).

IPOPT gets exact sparse first and second derivatives from CasADi's algorithmic differentiation.
``sqpmethod`` is a sparse SQP (the nearest open relative of the report's SNOPT). Its QP solver qrqp
needs a positive definite Hessian: on problems with an indefinite Lagrangian Hessian (the suspension,
where K(p) q is bilinear) the exact Hessian is convexified by clipping its eigenvalues (``convexify_strategy="eigen-clip"``; "regularize" stalled on the oscillator isolator) by
default; ``hessian_approximation="limited-memory"`` is the other option. Both are practical on small
problems only.
"""
from __future__ import annotations

import re

import casadi as ca
import numpy as np

from . import RawResult

IPOPT_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0, "ipopt.tol": 1e-8,
                  "ipopt.max_iter": 3000}
SQP_DEFAULTS = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                    "print_info": False, "error_on_fail": False},
                "print_header": False, "print_iteration": False, "print_status": False, "print_time": 0,
                "convexify_strategy": "eigen-clip", "max_iter": 500, "error_on_fail": False}


def build(nlp, solver: str, options: dict, verbose: bool = False):
    """CasADi ``nlpsol`` over the scaled NLP (with its parameters as ``p``)."""
    y, f, g = nlp.casadi_problem()
    opts = dict(IPOPT_DEFAULTS if solver == "ipopt" else SQP_DEFAULTS)
    if verbose:
        opts.update({"ipopt.print_level": 5, "print_time": 1} if solver == "ipopt"
                    else {"print_iteration": True, "print_status": True})
    opts.update(options)
    if solver == "ipopt":
        opts.setdefault("ipopt.mumps_scaling", 0)
        # MUMPS ordering QAMD, made for quasi-dense rows: the design and beta columns touch every grid
        # point. Measured on the suspension (TR, N = 1600, same 69 iterations): 4.6 s in IPOPT's
        # linear solves against 8.9 s with MUMPS's automatic choice; no change at N = 200.
        opts.setdefault("ipopt.mumps_pivot_order", 6)
    problem = {"x": y, "f": f, "g": g}
    if len(nlp.parameter_names):
        problem["p"] = nlp.parameter_symbols()
    try:
        return ca.nlpsol("dynopt", solver, problem, opts)
    except RuntimeError as err:
        raise ValueError(f"CasADi rejected the options for {solver}: {_option_error(err, solver, options)}") from None


def run(nlpsol, nlp, y0, multipliers=None) -> RawResult:
    """Call a built ``nlpsol`` with the NLP's current bounds and parameter values.

    ``multipliers`` : optional (lam_x, lam_g) of a previous solve of the same NLP (warm start).
    """
    lby, uby, lbg, ubg = nlp.scaled_bounds()
    args = {"x0": y0, "lbx": lby, "ubx": uby, "lbg": lbg, "ubg": ubg}
    if len(nlp.parameter_names):
        args["p"] = nlp.parameter_values()
    if multipliers is not None:
        args["lam_x0"], args["lam_g0"] = multipliers
    try:
        out = nlpsol(**args)
    except RuntimeError as err:
        return RawResult(np.asarray(y0, dtype=float), False, "solver_error", _short(err), 0)
    stats = nlpsol.stats()
    status = str(stats.get("return_status", "unknown"))
    raw = RawResult(np.ravel(np.array(out["x"])), bool(stats.get("success", False)), status, status,
                    int(stats.get("iter_count", 0)))
    raw.multipliers = (np.ravel(np.array(out["lam_x"])), np.ravel(np.array(out["lam_g"])))
    return raw


def solve(nlp, solver: str, y0, options: dict, verbose: bool = False) -> RawResult:
    """Build and solve the scaled NLP with CasADi's ``nlpsol`` (``solver="sqp"``: the library's own SQP
    of :mod:`dynopt_lite.solvers.sqp` over the same CasADi functions)."""
    if solver == "sqp":
        from .sqp import solve as sqp_solve
        return sqp_solve(nlp, y0, {**options, "verbose": bool(verbose or options.get("verbose", False))})
    return run(build(nlp, solver, options, verbose), nlp, y0)


_SOURCE = re.compile(r"^\.\.\./\S+:\d+:\s*")
_UNKNOWN = re.compile(r"Unknown option: (\S+)")
_SUGGESTION = re.compile(r'^> "([^"]+)"')


def _option_error(err: Exception, solver: str, options: dict) -> str:
    """CasADi's complaint about the options in one line: the line naming the option (its "Unknown
    option: ..." or IPOPT's "No such IPOPT option: ...") and CasADi's close names, without its source
    locations and option descriptions; otherwise its message and the options the caller gave."""
    lines = [_SOURCE.sub("", line).strip() for line in str(err).strip().splitlines()]
    lines = [line for line in lines if line]
    unknown = next((m.group(1) for m in map(_UNKNOWN.search, lines) if m), None)
    if unknown is not None:
        close = [m.group(1) for m in map(_SUGGESTION.match, lines) if m]
        text = f"unknown option {unknown!r}"
        if close:
            text += f"; close names: {', '.join(close)}"
        if solver == "ipopt" and not unknown.startswith("ipopt."):
            text += "; IPOPT's own options take the prefix 'ipopt.' (e.g. 'ipopt.max_iter')"
        return text
    ipopt = next((line for line in lines if line.startswith("No such IPOPT option")), None)
    if ipopt is not None:
        return ipopt + " (the name after 'ipopt.' must be one of IPOPT's options)"
    detail = " ".join(line for line in lines if not line.startswith("Error calling"))
    given = ", ".join(f"{key}={value!r}" for key, value in options.items())
    return detail + (f" (options given: {given})" if given else "") if detail else repr(err)


def _short(err: Exception) -> str:
    text = str(err).strip().splitlines()
    return text[-1] if text else repr(err)
