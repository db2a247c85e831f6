"""CasADi path: the NLP built symbolically once and solved by IPOPT or sqpmethod (+ qrqp).

IPOPT gets exact sparse first and second derivatives from CasADi's algorithmic differentiation.
``sqpmethod`` is a sparse SQP (the nearest open relative of the report's SNOPT). Its QP solver qrqp
needs a positive definite Hessian: on problems with an indefinite Lagrangian Hessian (the suspension,
where K(p) q is bilinear) the exact Hessian is convexified by clipping its eigenvalues
(``convexify_strategy="eigen-clip"``) by default; ``hessian_approximation="limited-memory"`` is the
other option. Both are practical on small problems only. A formulation may supply other defaults
(the conventional one: the QP solver ipqp), merged under the caller's options by
:class:`dynopt_lite.session.Session`. The solver classes are :class:`IPOPT` and :class:`SQPMethod`.
"""

from __future__ import annotations

import re
from typing import ClassVar

import casadi as ca
import numpy as np

from .base import Built, RawResult, Solver, WarmStart
from .blas import pin_casadi_blas

# IPOPT's sparse factorization calls the OpenBLAS of CasADi's build on small dense fronts, where more
# threads only spin (:mod:`dynopt_lite.solvers.blas`): one thread, set before any solve
pin_casadi_blas()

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
#: IPOPT's initial barrier parameter for a warm start from a successful Solution (unless given): a
#: good primal start is wasted if the barrier starts large (benchmarks/README.md has the measurement)
WARM_START_MU_INIT = 1e-4


class CasadiSolver(Solver):
    """A solver of CasADi's ``nlpsol`` over the scaled NLP (with its parameters as ``p``): the
    settings :attr:`base_options` (output off, tolerances), then :attr:`verbose_options` when
    verbose, then the caller's options over :attr:`~dynopt_lite.solvers.base.Solver.defaults`, then
    :attr:`fallback_options` where the caller has not chosen."""

    backend = "casadi"
    plugin: ClassVar[str] = ""
    base_options: ClassVar[dict] = {}
    verbose_options: ClassVar[dict] = {}
    fallback_options: ClassVar[dict] = {}
    records_iterations: ClassVar[bool] = False
    #: the prefix of the solver's own option names in CasADi's options (none: CasADi's names only)
    option_prefix: ClassVar[str] = ""
    option_prefix_hint: ClassVar[str] = ""

    def build(self, nlp) -> CasadiBuilt:
        return CasadiBuilt(self, nlp)

    def nlpsol_options(self, extra: dict | None = None, over: bool = False) -> dict:
        """The options of one ``nlpsol``: ``extra`` (a warm start's) under the caller's options, or
        over them when ``over``."""
        opts = {key: dict(value) if isinstance(value, dict) else value for key, value in self.base_options.items()}
        if self.verbose:
            opts.update(self.verbose_options)
        options = {**(extra or {}), **self.options} if not over else {**self.options, **(extra or {})}
        opts.update(options)
        for key, value in self.fallback_options.items():
            opts.setdefault(key, value)
        return opts


class IPOPT(CasadiSolver):
    """IPOPT (interior point, filter line search, MUMPS) with CasADi's exact sparse derivatives.

    ``ipopt.bound_relax_factor = 0`` by default: IPOPT otherwise relaxes each bound by a small amount
    in the solver's scaled units, which with the automatic scaling of :mod:`dynopt_lite.nlp` lets the
    min-max bound slip below the peak at the grid points on fine grids. MUMPS without its scaling
    and with the QAMD ordering (made for quasi-dense rows: the design and beta columns touch every
    grid point), unless given.

    A free horizon tightens ``ipopt.compl_inf_tol`` (the complementarity of the unscaled problem) to
    1e-12: the optimal T is set by the bound multipliers of all the force entries, each of the order
    of its interval's width h, so a complementarity of the order of ``ipopt.tol`` at termination leaves
    each force a slack of the order of tol / h from its bound and moves T by a multiple of N tol."""

    name = plugin = "ipopt"
    summary = "IPOPT, interior point with exact sparse derivatives (default)"
    defaults = {"ipopt.bound_relax_factor": 0.0}
    free_horizon_defaults = {"ipopt.compl_inf_tol": 1e-12}
    base_options = IPOPT_DEFAULTS
    verbose_options = {"ipopt.print_level": 5, "print_time": 1}
    fallback_options = {"ipopt.mumps_scaling": 0, "ipopt.mumps_pivot_order": 6}
    option_prefix = "ipopt."
    option_prefix_hint = "; IPOPT's own options take the prefix 'ipopt.' (e.g. 'ipopt.max_iter')"
    warm_start_options = {"ipopt.mu_init": WARM_START_MU_INIT}
    dual_warm_start_options = {
        "ipopt.warm_start_init_point": "yes",
        "ipopt.mu_init": WARM_START_MU_INIT,
        "ipopt.warm_start_bound_push": 1e-6,
        "ipopt.warm_start_mult_bound_push": 1e-6,
    }

    def build(self, nlp) -> CasadiBuilt:
        # the caller who sets warm_start_init_point decides the warm start: no second nlpsol
        built = CasadiBuilt(self, nlp)
        if "ipopt.warm_start_init_point" in self.given:
            built.dual_options = None
        return built


class SQPMethod(CasadiSolver):
    """CasADi's sparse SQP ``sqpmethod`` with the QP solver qrqp and eigenvalue clipping of an
    indefinite Hessian (``convexify_strategy="eigen-clip"``); its iterations are recorded by an
    ``iteration_callback`` (unless the caller gives one)."""

    name = plugin = "sqpmethod"
    summary = "CasADi's sqpmethod with qrqp (small problems)"
    base_options = SQP_DEFAULTS
    verbose_options = {"print_iteration": True, "print_status": True}
    records_iterations = True


class CasadiBuilt(Built):
    """The ``nlpsol`` of a :class:`CasadiSolver` over one NLP, created at the first run that needs it
    (cold, or with a warm start's options: one ``nlpsol`` per kind, kept)."""

    def __init__(self, solver: CasadiSolver, nlp):
        super().__init__(solver, nlp)
        self.dual_options = solver.dual_warm_start_options or None
        self._nlpsols = {}
        self.last = None

    def nlpsol(self, kind: str = "cold"):
        """The ``nlpsol`` for a cold start, a primal (``"primal"``) or a primal-dual (``"dual"``) warm start."""
        if kind not in self._nlpsols:
            solver = self.solver
            if kind == "dual":
                options = solver.nlpsol_options(self.dual_options, over=True)
            else:
                options = solver.nlpsol_options(solver.warm_start_options if kind == "primal" else None)
            with self.building():
                self._nlpsols[kind] = _nlpsol(self.nlp, solver, options)
        return self._nlpsols[kind]

    def stats(self) -> dict:
        """``stats()`` of the last ``nlpsol`` that ran (CasADi's dict, IPOPT's iteration table included)."""
        return self.last.stats() if self.last is not None else {}

    def run(self, y0, warm: WarmStart | None = None, nlp=None) -> RawResult:
        if warm is None:
            kind = "cold"
        elif warm.multipliers is None:
            kind = "primal" if self.solver.warm_start_options else "cold"
        else:
            kind = "dual" if self.dual_options else "cold"
        multipliers = warm.multipliers if warm is not None else None
        return self.timed(lambda: self._run(self.nlpsol(kind), nlp or self.nlp, y0, multipliers))

    def _run(self, nlpsol, nlp, y0, multipliers) -> RawResult:
        self.last = nlpsol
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
            np.ravel(np.array(out["x"])),
            bool(stats.get("success", False)),
            status,
            status,
            int(stats.get("iter_count", 0)),
        )
        raw.multipliers = (np.ravel(np.array(out["lam_x"])), np.ravel(np.array(out["lam_g"])))
        raw.history = recorder.records if recorder is not None else _ipopt_history(stats)
        raw.stats = {key: value for key, value in stats.items() if isinstance(value, (bool, int, float, str))}
        raw.timings = {key: float(value) for key, value in raw.stats.items() if key.startswith(("t_wall_", "t_proc_"))}
        return raw


def _nlpsol(nlp, solver: CasadiSolver, opts: dict):
    """CasADi ``nlpsol`` of ``solver`` over the scaled NLP, with the options ``opts``."""
    y, f, g = nlp.casadi_problem()
    problem = {"x": y, "f": f, "g": g}
    if len(nlp.parameter_names):
        problem["p"] = nlp.parameter_symbols()
    recorder = None
    if solver.records_iterations and "iteration_callback" not in opts:
        recorder = opts["iteration_callback"] = _SqpRecorder(problem)
    try:
        nlpsol = ca.nlpsol("dynopt", solver.plugin, problem, opts)
    except RuntimeError as err:
        raise ValueError(
            f"CasADi rejected the options for {solver.name}: {_option_error(err, solver, solver.given)}"
        ) from None
    nlpsol.history_recorder = recorder  # kept alive with the solver, read by run()
    return nlpsol


def build(nlp, solver: str, options: dict, verbose: bool = False) -> Built:
    """The registered CasADi-backend solver ``solver`` built over the scaled NLP
    (:mod:`dynopt_lite.solvers.registry`)."""
    from .registry import solver_class

    return solver_class(solver, "casadi")(options, verbose).build(nlp)


def run(built: Built, nlp, y0, multipliers=None) -> RawResult:
    """Run a solver built by :func:`build` on ``nlp`` (the built NLP or a rebinding) from ``y0``;
    ``multipliers`` (lam_x, lam_g) of a previous solve warm-start it."""
    return built.run(y0, None if multipliers is None else WarmStart(multipliers), nlp=nlp)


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
        lam_g = type(y).sym("lam_g", g.numel())  # SX or MX, as the problem's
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
    """Build and run the CasADi-backend solver ``solver`` over the scaled NLP from ``y0``."""
    return build(nlp, solver, options, verbose).run(y0)


_SOURCE = re.compile(r"^\.\.\./\S+:\d+:\s*")
_UNKNOWN = re.compile(r"Unknown option: (\S+)")
_SUGGESTION = re.compile(r'^> "([^"]+)"')


def _option_error(err: Exception, solver: CasadiSolver, options: dict) -> str:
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
        if solver.option_prefix and not unknown.startswith(solver.option_prefix):
            text += solver.option_prefix_hint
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
