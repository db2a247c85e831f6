"""CasADi path: the NLP built symbolically once and solved by IPOPT or sqpmethod (+ qrqp).

IPOPT gets exact sparse first and second derivatives from CasADi's algorithmic differentiation.
``sqpmethod`` is a sparse SQP (the nearest open relative of the report's SNOPT). Its QP solver qrqp
needs a positive definite Hessian: on problems with an indefinite Lagrangian Hessian (the suspension,
where K(p) q is bilinear) the exact Hessian is convexified by clipping its eigenvalues
(``convexify_strategy="eigen-clip"``) by default; ``hessian_approximation="limited-memory"`` is the
other option. Both are practical on small problems only. A formulation may supply other defaults
(the conventional one: the QP solver ipqp), merged under the caller's options by
:func:`dynopt_lite.api.solve`.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np

from . import RawResult

IPOPT_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0, "ipopt.tol": 1e-8, "ipopt.max_iter": 3000}
SQP_DEFAULTS = {
    "qpsol": "qrqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "print_time": 0,
    "convexify_strategy": "eigen-clip",
    "max_iter": 500,
    "error_on_fail": False,
}


def build(nlp, solver: str, options: dict, verbose: bool = False):
    """CasADi ``nlpsol`` over the scaled NLP (with its parameters as ``p``); for ``solver="sqp"`` the
    library's own SQP built over the same CasADi functions (:class:`dynopt_lite.solvers.sqp.BuiltSQP`)."""
    if solver == "sqp":
        from .sqp import BuiltSQP

        return BuiltSQP(nlp, {**options, "verbose": bool(verbose or options.get("verbose", False))})
    y, f, g = nlp.casadi_problem()
    opts = dict(IPOPT_DEFAULTS if solver == "ipopt" else SQP_DEFAULTS)
    if verbose:
        opts.update(
            {"ipopt.print_level": 5, "print_time": 1}
            if solver == "ipopt"
            else {"print_iteration": True, "print_status": True}
        )
    opts.update(options)
    if solver == "ipopt":
        opts.setdefault("ipopt.mumps_scaling", 0)
        # MUMPS ordering QAMD, made for quasi-dense rows: the design and beta columns touch every grid
        # point (benchmarks/README.md has the measurement)
        opts.setdefault("ipopt.mumps_pivot_order", 6)
    problem = {"x": y, "f": f, "g": g}
    if len(nlp.parameter_names):
        problem["p"] = nlp.parameter_symbols()
    recorder = None
    if solver == "sqpmethod" and "iteration_callback" not in opts:
        recorder = opts["iteration_callback"] = _SqpRecorder(problem)
    try:
        nlpsol = ca.nlpsol("dynopt", solver, problem, opts)
    except RuntimeError as err:
        raise ValueError(f"CasADi rejected the options for {solver}: {_option_error(err, solver, options)}") from None
    nlpsol.history_recorder = recorder  # kept alive with the solver, read by run()
    return nlpsol


def run(nlpsol, nlp, y0, multipliers=None) -> RawResult:
    """Call a built ``nlpsol`` with the NLP's current bounds and parameter values.

    ``multipliers`` : optional (lam_x, lam_g) of a previous solve of the same NLP (warm start).
    """
    if not isinstance(nlpsol, ca.Function):  # the library's SQP (build with solver="sqp")
        return nlpsol.run(nlp, y0, multipliers)
    lby, uby, lbg, ubg = nlp.scaled_bounds()
    args = {"x0": y0, "lbx": lby, "ubx": uby, "lbg": lbg, "ubg": ubg}
    if len(nlp.parameter_names):
        args["p"] = nlp.parameter_values()
    if multipliers is not None:
        args["lam_x0"], args["lam_g0"] = multipliers
    recorder = getattr(nlpsol, "history_recorder", None)
    if recorder is not None:
        recorder.start(args)
    try:
        out = nlpsol(**args)
    except RuntimeError as err:
        return RawResult(np.asarray(y0, dtype=float), False, "solver_error", _short(err), 0)
    stats = nlpsol.stats()
    status = str(stats.get("return_status", "unknown"))
    raw = RawResult(
        np.ravel(np.array(out["x"])), bool(stats.get("success", False)), status, status, int(stats.get("iter_count", 0))
    )
    raw.multipliers = (np.ravel(np.array(out["lam_x"])), np.ravel(np.array(out["lam_g"])))
    raw.history = recorder.records if recorder is not None else _ipopt_history(stats)
    return raw


def _ipopt_history(stats) -> list[dict] | None:
    """IPOPT's per-iteration table (``stats()["iterations"]``, entry 0 the start) as RawResult.history."""
    table = stats.get("iterations")
    if not table or "obj" not in table:
        return None
    names = {
        "obj": "objective",
        "inf_pr": "primal_infeasibility",
        "inf_du": "dual_infeasibility",
        "mu": "barrier_parameter",
        "alpha_pr": "step_length",
        "alpha_du": "dual_step_length",
        "d_norm": "step_norm",
        "regularization_size": "regularization",
    }
    return [
        {"iteration": k, **{new: float(table[old][k]) for old, new in names.items() if old in table}}
        for k in range(len(table["obj"]))
    ]


class _SqpRecorder(ca.Callback):
    """sqpmethod's ``iteration_callback``: one history entry per iterate (the start first) with the
    objective, the primal infeasibility (largest bound or constraint violation), the dual infeasibility
    (largest entry of the gradient of the Lagrangian) and the step norm, all of the scaled NLP."""

    def __init__(self, problem):
        ca.Callback.__init__(self)
        y, f, g = problem["x"], problem["f"], problem["g"]
        lam_g = ca.SX.sym("lam_g", g.numel())
        inputs = [y, lam_g] + ([problem["p"]] if "p" in problem else [])
        self._gradient = ca.Function("grad_lagrangian", inputs, [ca.gradient(f + ca.dot(lam_g, g), y)])
        self._sizes = {
            "x": y.numel(),
            "lam_x": y.numel(),
            "g": g.numel(),
            "lam_g": g.numel(),
            "f": 1,
            "lam_p": problem["p"].numel() if "p" in problem else 0,
        }
        self.records, self._args = [], {}
        self.construct("dynopt_sqp_history", {})

    def start(self, args):
        """Forget the last solve's records; keep its bounds and parameters for the measures."""
        self.records, self._args = [], {key: np.ravel(np.array(value, dtype=float)) for key, value in args.items()}

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        size = self._sizes.get(ca.nlpsol_out(i), 0)
        return ca.Sparsity.dense(size, 1) if size else ca.Sparsity(0, 0)

    def eval(self, arg):
        values = {ca.nlpsol_out(i): np.ravel(np.array(a, dtype=float)) for i, a in enumerate(arg)}
        a = self._args
        y, g = values["x"], values["g"]
        primal = max(
            np.max(a["lbg"] - g, initial=0.0),
            np.max(g - a["ubg"], initial=0.0),
            np.max(a["lbx"] - y, initial=0.0),
            np.max(y - a["ubx"], initial=0.0),
        )
        inputs = [y, values["lam_g"]] + ([a["p"]] if "p" in a else [])
        gradient = np.ravel(np.array(self._gradient(*inputs))) + values["lam_x"]
        step = float(np.max(np.abs(y - self._last), initial=0.0)) if self.records else 0.0
        self._last = y
        self.records.append(
            {
                "iteration": len(self.records),
                "objective": float(values["f"][0]),
                "primal_infeasibility": float(primal),
                "dual_infeasibility": float(np.max(np.abs(gradient), initial=0.0)),
                "step_norm": step,
            }
        )
        return [0]


def solve(nlp, solver: str, y0, options: dict, verbose: bool = False) -> RawResult:
    """Build and solve the scaled NLP with CasADi's ``nlpsol`` (``solver="sqp"``: the library's own SQP
    of :mod:`dynopt_lite.solvers.sqp` over the same CasADi functions)."""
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
