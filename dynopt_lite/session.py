"""The one solve pipeline: a :class:`Session` builds a formulation's NLP and its solver once and runs
it many times.

    session = Session(problem, "tr", 101)          # check, transcribe, scale, build the solver
    first = session.solve()                        # a Solution
    again = session.solve(changed_problem)         # the same NLP rebound: new bounds and parameters

:func:`dynopt_lite.solve` is one session and one solve; :func:`dynopt_lite.simulate_formulation` is a
session of Newton's method on the square system; the widgets' re-solves (:mod:`dynopt_lite.resolve`)
and the harness (:mod:`dynopt_lite.compare`, through ``solve``) go through it too.

Steps of the build: the inputs are checked (problem, formulation and its options, backend and solver,
scaling, the solver's options), the grid is checked before anything large is allocated
(:func:`dynopt_lite.gridcheck.check_grid`), the formulation is built on the grid, the starting point
is made from ``initial_guess`` (:func:`dynopt_lite.guesses.starting_point`), the NLP-like object is
made and scaled (``make_nlp``), and the solver is built over it (:mod:`dynopt_lite.solvers`). Solver
options: the solver class's defaults, the formulation's (its entry's ``solver_defaults``), the
caller's, in that order of precedence (the caller's last).

Warm starts: a successful Solution as ``initial_guess`` starts the solver warm (primal: IPOPT's barrier
then starts small); every later :meth:`Session.solve` without a guess starts from the last successful
optimum with its multipliers.
"""

from __future__ import annotations

import time

import numpy as np

from .feasibility import grid_violations, is_feasible, verdict
from .formulations import check_formulation_options, default_solver, formulation_entry
from .formulations.first_order import numeric_states
from .gridcheck import check_grid
from .guesses import starting_point
from .horizon import horizon_stats
from .multipliers import kkt_outputs
from .problem import Problem
from .results import Solution
from .solvers import SOLVERS, EvaluationError, RawResult, WarmStart, solver_class
from .validation import check_choice


class Session:
    """A formulation's NLP and solver, built once; :meth:`solve` runs them.

    Parameters
    ----------
    problem : Problem
        The first member of the family; later members passed to :meth:`solve` must have the same
        structure (model, design variables, constraint groups and functions) and may differ in the
        values of ``parameters`` and in bounds.
    formulation : str
        One of :data:`dynopt_lite.formulations.FORMULATIONS`.
    nodes : int
        Grid points N + 1.
    backend, solver : str
        A backend and one of its solvers (:data:`dynopt_lite.solvers.SOLVERS`; default
        :func:`dynopt_lite.formulations.default_solver`), or ``kind="square"`` with Newton's method.
    initial_guess
        As in :func:`dynopt_lite.solve`; it also sets the NLP's scaling.
    scaling, verbose : bool
    formulation_options : dict, optional
    parameters : sequence of str
        Model parameters kept symbolic in the NLP (new values cost a solve, not a build).
    hold : dict, optional
        Blocks of the decision vector held at their start (block name -> value set in the start,
        None: the start's own); the solver gets the other entries as ``unknowns`` (square systems).
    kind : {"optimizer", "square"}
        The kind of solver (see :class:`dynopt_lite.solvers.Solver`).
    **options
        Solver options, over the solver's and the formulation's defaults.
    """

    def __init__(
        self,
        problem: Problem,
        formulation: str = "tr",
        nodes: int = 101,
        backend: str = "casadi",
        solver: str | None = None,
        initial_guess="simulation",
        scaling: bool = True,
        verbose: bool = False,
        formulation_options: dict | None = None,
        parameters=(),
        hold: dict | None = None,
        kind: str = "optimizer",
        **options,
    ):
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
        self.entry = entry = formulation_entry(formulation)
        if solver is None:
            check_choice("backend", backend, SOLVERS)
            solver = default_solver(formulation, backend)
        solver_type = solver_class(solver, backend, kind)
        if not isinstance(scaling, bool):
            raise TypeError(f"scaling must be True or False; got {scaling!r}")
        self.formulation_options = check_formulation_options(formulation, formulation_options)
        solver_type.check_options(options)
        # a square system is built and traced, then solved by Newton's method: no optimizer's memory
        check_grid(problem, entry, nodes, self.formulation_options, backend if kind == "optimizer" else None)
        start = time.perf_counter()
        self.formulation, self.nodes, self.backend, self.solver = formulation, nodes, backend, solver
        transcription = entry(problem, nodes, **self.formulation_options)
        z0 = _start(transcription, starting_point(problem, initial_guess, entry), initial_guess)
        if hold:
            options["unknowns"] = self._hold(transcription, z0, hold)
        self.nlp = transcription.make_nlp(z0, scaling, parameters=tuple(parameters))
        free = solver_type.free_horizon_defaults if problem.free_horizon is not None else {}
        merged = {**free, **transcription.built_solver_defaults(backend, solver), **options}
        self.solver_instance = solver_type(merged, verbose=verbose)
        self.built = self.solver_instance.build(self.nlp)
        self.build_time = time.perf_counter() - start
        self._pending_build = self.build_time
        self._first_warm = _warm_from(initial_guess)
        self.last = None
        self._multipliers = None

    @staticmethod
    def _hold(transcription, z0, hold: dict) -> np.ndarray:
        """Set the held blocks of ``z0``; the indices of the other entries."""
        blocks = transcription.layout.blocks
        held = np.zeros(transcription.layout.size, dtype=bool)
        for name, value in hold.items():
            if name not in blocks:
                continue
            block = blocks[name]
            held[block.slice] = True
            if value is not None:
                z0[block.slice] = np.tile(np.asarray(value, dtype=float), block.cols)
        return np.flatnonzero(~held)

    def solve(self, problem: Problem | None = None, initial_guess=None) -> Solution:
        """Solve ``problem`` (default: the first one) with the built NLP and solver.

        Without ``initial_guess``: from the last successful optimum of this session with its
        multipliers (warm), or from the session's start. With one (any ``initial_guess`` of
        :func:`dynopt_lite.solve`): from that, warm when it is a successful Solution.
        """
        start = time.perf_counter()
        if problem is None:
            nlp = self.nlp
        else:
            nlp = self.nlp.rebind(self.entry(problem, self.nodes, **self.formulation_options))
        transcription = nlp.transcription
        if initial_guess is None and self.last is not None:
            z0, warm = self.last.z, WarmStart(self._multipliers)
        elif initial_guess is None:
            z0, warm = nlp.z0, self._first_warm
        else:
            z0 = _start(transcription, starting_point(transcription.problem, initial_guess, self.entry), initial_guess)
            warm = _warm_from(initial_guess)
        y0 = nlp.to_scaled(np.clip(z0, nlp.lbz, nlp.ubz))
        build_time = time.perf_counter() - start + self._pending_build
        self._pending_build = 0.0
        start = time.perf_counter()
        try:
            raw = self.built.run(y0, warm, nlp=nlp)
        except EvaluationError as err:
            raw = RawResult(y0, False, err.status, str(err), 0)
        solve_time = time.perf_counter() - start
        arguments = (self.backend, self.solver, build_time, solve_time, self.formulation_options)
        try:
            solution = solution_of(transcription.problem, transcription, nlp, raw, *arguments)
        except EvaluationError as err:  # the solver's last point cannot be evaluated: report the start
            raw = RawResult(
                y0, False, err.status, f"the solver's last point cannot be evaluated: {err}", raw.iterations
            )
            solution = solution_of(transcription.problem, transcription, nlp, raw, *arguments)
        if self.solver_instance.kind == "square":
            # a square system is solved when Newton's relative residual is at round-off, whatever
            # the absolute size of rows with 1/h^2 factors
            solution.success, solution.status = raw.success, raw.status
        if solution.success:
            self.last, self._multipliers = solution, raw.multipliers
        return solution


def _start(transcription, start, initial_guess):
    """The decision vector of ``start`` = (trajectory, design); a free horizon starts at the optimal T
    of a Solution given as ``initial_guess`` (its horizon, fixed or free), else at its own start."""
    if getattr(transcription, "free_horizon", None) is None:
        return transcription.initial_guess(*start)
    horizon = float(initial_guess.problem.horizon) if isinstance(initial_guess, Solution) else None
    return transcription.initial_guess(*start, horizon=horizon)


def _warm_from(initial_guess) -> WarmStart | None:
    """A primal warm start from a successful Solution, else None."""
    return WarmStart() if isinstance(initial_guess, Solution) and initial_guess.success else None


def solution_of(
    problem, transcription, nlp, raw: RawResult, backend, solver, build_time, solve_time, formulation_options
) -> Solution:
    """The Solution of every formulation: the NLP-like object's point ``raw.y`` (unscaled by its
    ``s_z``), its values and grid violations per constraint group, feasibility judged in the row
    units the solver saw (``s_g``), and the formulation's nodal values, interpolant and stats (the
    solver's ``timings`` and scalar ``stats`` under ``stats["timings"]`` and ``stats["solver_stats"]``)."""
    z = nlp.from_scaled(raw.y)
    cost, g = nlp.evaluate(z)
    # a free horizon: post-processed on the fixed-horizon problem at the optimal T (same layout prefix)
    held = transcription.at_optimal_horizon(z, **formulation_options)
    amounts, times = grid_violations(held.groups, nlp.lbg, nlp.ubg, g)
    success, status, message = verdict(raw, amounts, times, is_feasible(nlp.lbg, nlp.ubg, g, nlp.s_g))
    q, qd, qdd, u = held.numeric_node_values(z)
    n_eq = int(np.sum(nlp.lbg == nlp.ubg))
    blocks = transcription.layout.blocks
    stats = {
        "iterations": raw.iterations,
        "wall_time_s": solve_time,
        "build_time_s": build_time,
        "n_variables": nlp.n_z,
        "n_equality": n_eq,
        "n_inequality": nlp.n_g - n_eq,
        "jac_nnz": nlp.jacobian_nonzeros,
        "peak_index": blocks["peak"].start if "peak" in blocks else None,
        **transcription.solution_stats(),
        **horizon_stats(transcription, nlp, raw, z),
        "timings": dict(raw.timings),
        "solver_stats": dict(raw.stats),
    }
    design = {name: float(z[blocks["design"].start + i]) for i, name in enumerate(problem.design_names)}
    return Solution(
        problem=held.problem,
        formulation=transcription.name,
        backend=backend,
        solver=solver,
        nodes=transcription.nodes,
        design=design,
        cost=cost,
        status=status,
        message=message,
        success=success,
        t=held.t,
        q=q,
        qd=qd,
        qdd=qdd,
        u=u,
        stats=stats,
        violations=amounts,
        violation_times=times,
        interpolant=held.solution_interpolant(z),
        x=numeric_states(held, z),
        z=z,
        formulation_options=dict(formulation_options),
        **kkt_outputs(nlp, raw),
    )
