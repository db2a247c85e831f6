"""The entry points: :func:`solve` (design optimization) and :func:`simulate_formulation`
(simulation by optimization: the design fixed and no cost, each simultaneous formulation is a square
system whose solution is the response, the report's point (iii))."""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .feasibility import grid_violations, is_feasible, verdict
from .formulations import SIMULTANEOUS, default_solver, formulation_entry, option_names
from .gridcheck import check_grid
from .multipliers import kkt_outputs
from .nlp import NLP
from .problem import Problem
from .results import Solution
from .simulation import constant_force, simulate
from .solvers import SOLVERS, EvaluationError, RawResult
from .validation import check_choice, check_finite_scalar, check_int, check_keys

#: IPOPT's initial barrier parameter for a warm start from a successful Solution (unless given): a
#: good primal start is wasted if the barrier starts large (benchmarks/README.md has the measurement)
WARM_START_MU_INIT = 1e-4


def formulation_option_names(formulation: str) -> tuple[str, ...]:
    """The options formulation ``formulation`` takes (``formulation_options`` keys), read from the
    signature of its registry entry's constructor."""
    return option_names(formulation)


def _check_formulation_options(formulation: str, options) -> dict:
    """``options`` as a dict, if a mapping holding only options of ``formulation``."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"formulation_options must be a mapping (dict) of option name to value; got "
            f"{type(options).__name__} {options!r}"
        )
    check_keys("formulation option", options, formulation_option_names(formulation), f" of formulation {formulation!r}")
    return dict(options)


def _start(problem: Problem, initial_guess, entry):
    """(trajectory or None, design) that start formulation ``entry``: a trajectory for those that
    represent one (:func:`_trajectory_source`), only the design for the others (a Solution's design,
    or the problem's starting design for "simulation")."""
    if entry.trajectory_guess:
        return _trajectory_source(problem, initial_guess)
    if isinstance(initial_guess, Solution):
        return None, initial_guess.design_vector
    if isinstance(initial_guess, str) and initial_guess == "simulation":
        return None, problem.design_start()
    raise ValueError(
        f"initial_guess for formulation {entry.name!r} must be 'simulation' (start at the "
        f"problem's starting design) or a Solution (start at its design): the formulation "
        f"simulates every design itself, so a trajectory cannot start it; got {initial_guess!r}"
    )


def _trajectory_source(problem: Problem, initial_guess):
    """(callable t -> (q, qd, qdd, u), design) for the requested initial guess."""
    if isinstance(initial_guess, Solution):
        return initial_guess.interpolant, initial_guess.design_vector
    if callable(initial_guess):
        return _checked_trajectory(problem, initial_guess), problem.design_start()
    check_choice("initial_guess", initial_guess, ("simulation", "interpolation"))
    design = problem.design_start()
    if initial_guess == "simulation":
        if problem.initial_state is not None:
            return simulate(problem, design, rtol=1e-8, atol=1e-10), design
        warnings.warn(
            f"initial_guess='simulation' needs an initial state, which problem {problem.name!r} "
            "does not fix; using 'interpolation' (give a callable t -> (q, qd, qdd, u) for a better "
            "start)",
            stacklevel=3,
        )
    return _interpolation(problem), design


def _checked_trajectory(problem: Problem, trajectory):
    """Wrap a user trajectory t -> (q, qd, qdd, u), checking the shapes it returns."""
    n, nu = problem.model.n, problem.model.nu

    def at(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        values = trajectory(t)
        if not isinstance(values, (tuple, list)) or len(values) != 4:
            raise TypeError("initial_guess callable must return a tuple (q, qd, qdd, u)")
        out = []
        for name, value, rows in zip(("q", "qd", "qdd", "u"), values, (n, n, n, nu)):
            if name == "u" and nu == 0:
                out.append(None)
                continue
            if value is None and name == "u":
                value = np.repeat(problem.force_start[:, None], t.size, axis=1)
            value = np.asarray(value, dtype=float)
            if value.shape != (rows, t.size):
                raise ValueError(
                    f"initial_guess callable: {name} must have shape ({rows}, {t.size}) for "
                    f"{t.size} times; got {value.shape}"
                )
            if not np.all(np.isfinite(value)):
                raise ValueError(f"initial_guess callable: {name} contains NaN or infinite values")
            out.append(value)
        return tuple(out)

    return at


def _interpolation(problem: Problem):
    """Straight line between the given initial and final displacements (zeros where not given)."""
    n, T = problem.model.n, problem.horizon
    q0 = problem.initial_state[0] if problem.initial_state is not None else np.zeros(n)
    qT = q0
    if problem.final_state is not None and problem.final_state[0] is not None:
        qT = np.asarray(problem.final_state[0], dtype=float)
    force = constant_force(problem.force_start) if problem.model.nu else None

    def at(t):
        t = np.atleast_1d(t)
        s = t / T
        q = q0[:, None] * (1 - s) + qT[:, None] * s
        qd = np.repeat(((qT - q0) / T)[:, None], t.size, axis=1)
        return q, qd, np.zeros_like(q), (force(t) if force is not None else None)

    return at


def solve(
    problem: Problem,
    formulation: str = "tr",
    nodes: int = 101,
    backend: str = "casadi",
    solver: str | None = None,
    initial_guess="simulation",
    scaling: bool = True,
    verbose: bool = False,
    formulation_options: dict | None = None,
    **options,
) -> Solution:
    """Solve a dynamic response optimization problem.

    Every formulation takes the same path: its registry entry
    (:func:`dynopt_lite.formulations.formulation_entry`) builds the formulation on the grid and the
    NLP-like object the backend solves (scaled by :func:`dynopt_lite.nlp.choose_scaling`), and one
    builder makes the Solution. Before anything large is allocated the grid is checked
    (:func:`dynopt_lite.gridcheck.check_grid`): a ValueError when its estimated memory exceeds what
    the machine has available, a UserWarning when it is too coarse for the model's fastest mode.

    Parameters
    ----------
    problem : Problem
    formulation : str
        One of :data:`dynopt_lite.formulations.FORMULATIONS`.
    nodes : int
        Number of grid points N + 1.
    backend : {"casadi", "scipy"}
    solver : str, optional
        casadi: "ipopt" or "sqpmethod"; scipy: "trust-constr" or "slsqp". Default (one rule for every
        formulation, :func:`dynopt_lite.formulations.default_solver`): IPOPT on CasADi; on SciPy
        trust-constr where the formulation has exact Lagrangian Hessians (the simultaneous ones),
        otherwise SLSQP (the conventional one).
    initial_guess : "simulation" (default), "interpolation", a Solution (warm start, any
        formulation or grid; with IPOPT the initial barrier parameter is then 1e-4 unless given), or a
        callable t -> (q, qd, qdd, u) returning blocks (n, K), (n, K), (n, K), (nu, K) (u may be None).
        A formulation that only takes a design (the conventional one) accepts "simulation" (the
        problem's starting design) or a Solution (its design); the others raise a ValueError.
    scaling : bool
        Automatic scaling of variables, constraints and cost (see :mod:`dynopt_lite.nlp`).
    formulation_options : dict, optional
        Options of the formulation: the keyword arguments of its entry's constructor (e.g.
        ``{"accelerations": "variables"}`` for tr and hs, ``{"beta": 0.25, "gamma": 0.5}`` for
        newmark, ``{"gradient": "adjoint"}`` for conventional).
    **options
        Passed to the solver (CasADi option names such as ``"ipopt.max_iter"``, or SciPy's
        ``maxiter``), over the formulation's solver defaults (its entry's ``solver_defaults``).
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    entry = formulation_entry(formulation)
    check_choice("backend", backend, SOLVERS)
    solver = default_solver(formulation, backend) if solver is None else solver
    check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    if not isinstance(scaling, bool):
        raise TypeError(f"scaling must be True or False; got {scaling!r}")
    formulation_options = _check_formulation_options(formulation, formulation_options)
    if backend == "scipy":
        from .solvers.scipy_backend import check_options

        check_options(solver, options)
    check_grid(problem, entry, nodes, formulation_options, backend)
    start = time.perf_counter()
    built = entry(problem, nodes, **formulation_options)
    z0 = built.initial_guess(*_start(problem, initial_guess, entry))
    nlp = built.make_nlp(z0, scaling)
    build_time = time.perf_counter() - start
    y0 = nlp.to_scaled(nlp.z0)
    start = time.perf_counter()
    if backend == "casadi":
        from .solvers.casadi_backend import solve as backend_solve
    else:
        from .solvers.scipy_backend import solve as backend_solve
    options = {**entry.solver_defaults(backend, solver), **options}
    if isinstance(initial_guess, Solution) and initial_guess.success and backend == "casadi" and solver == "ipopt":
        options.setdefault("ipopt.mu_init", WARM_START_MU_INIT)
    try:
        raw = backend_solve(nlp, solver, y0, options, verbose=verbose)
    except EvaluationError as err:
        raw = RawResult(y0, False, err.status, str(err), 0)
    solve_time = time.perf_counter() - start
    return _solution(problem, built, nlp, raw, backend, solver, build_time, solve_time, formulation_options)


def _solution(
    problem, transcription, nlp, raw: RawResult, backend, solver, build_time, solve_time, formulation_options
):
    """The Solution of every formulation: the NLP-like object's point ``raw.y`` (unscaled by its
    ``s_z``), its values and grid violations per constraint group, feasibility judged in the row
    units the solver saw (``s_g``), and the formulation's nodal values, interpolant and stats."""
    z = nlp.from_scaled(raw.y)
    cost, g = nlp.evaluate(z)
    amounts, times = grid_violations(transcription.groups, nlp.lbg, nlp.ubg, g)
    success, status, message = verdict(raw, amounts, times, is_feasible(nlp.lbg, nlp.ubg, g, nlp.s_g))
    q, qd, qdd, u = transcription.numeric_node_values(z)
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
    }
    design = {name: float(z[blocks["design"].start + i]) for i, name in enumerate(problem.design_names)}
    return Solution(
        problem=problem,
        formulation=transcription.name,
        backend=backend,
        solver=solver,
        nodes=transcription.nodes,
        design=design,
        cost=cost,
        status=status,
        message=message,
        success=success,
        t=transcription.t,
        q=q,
        qd=qd,
        qdd=qdd,
        u=u,
        stats=stats,
        violations=amounts,
        violation_times=times,
        interpolant=transcription.interpolant(z),
        z=z,
        formulation_options=dict(formulation_options),
        **kkt_outputs(nlp, raw),
    )


def transcribe(problem: Problem, formulation: str = "tr", nodes: int = 101, **formulation_options):
    """The Transcription of ``problem`` by a simultaneous formulation: its layout, constraint groups,
    ``evaluate(z)``, ``constraint_values(z)``, ``jacobian(z)`` and ``jacobian_blocks()``."""
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    check_choice("formulation", formulation, SIMULTANEOUS)
    _check_formulation_options(formulation, formulation_options)
    entry = formulation_entry(formulation)
    check_grid(problem, entry, nodes, formulation_options)
    return entry(problem, nodes, **formulation_options)


def simulate_formulation(
    problem: Problem,
    formulation: str = "tr",
    nodes: int = 101,
    tolerance: float = 1e-12,
    max_iterations: int = 20,
    **formulation_options,
) -> Solution:
    """Simulation by optimization: solve the square system of a simultaneous formulation.

    The design is fixed at the problem's starting design; the forces at its starting forces. The
    defects and boundary conditions form a square nonlinear system in the trajectory variables,
    solved by Newton's method with an exact sparse Jacobian and a sparse direct solve, until the
    residual relative to the size of the equations' terms is below ``tolerance`` or stagnates
    (success needs at most 1e-10).
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    check_choice("formulation", formulation, SIMULTANEOUS)
    _check_formulation_options(formulation, formulation_options)
    entry = formulation_entry(formulation)
    tolerance = check_finite_scalar("tolerance (Newton's relative residual)", tolerance, positive=True)
    max_iterations = check_int("max_iterations (Newton iterations)", max_iterations, 1)
    sim_problem = problem.replace(cost=None, path_constraints=(), design_constraints=())
    check_grid(sim_problem, entry, nodes, formulation_options)
    start = time.perf_counter()
    transcription = entry(sim_problem, nodes, **formulation_options)
    source, design = _trajectory_source(sim_problem, "interpolation")
    z = transcription.initial_guess(source, design)
    fixed = np.zeros(transcription.layout.size, dtype=bool)
    for name in ("design", "u"):
        if name in transcription.layout.blocks:
            fixed[transcription.layout.blocks[name].slice] = True
    if transcription.nu:
        z[transcription.layout.blocks["u"].slice] = np.tile(problem.force_start, transcription.layout.blocks["u"].cols)
    free = np.flatnonzero(~fixed)
    nlp = NLP(transcription, z, scaling=False)
    if nlp.n_g != free.size:
        raise ValueError(
            f"simulation mode needs a square system: {nlp.n_g} equations for {free.size} "
            f"unknowns (give exactly the initial state as boundary condition)"
        )
    jac = nlp.numeric().jacobian_unscaled
    iterations, previous = 0, np.inf
    # Newton until the residual (relative to the size of the equations' terms, |J| |z|) reaches
    # ``tolerance`` or stops decreasing: round-off sets a floor that grows with 1/h^2
    for iterations in range(1, max_iterations + 1):
        _, g = nlp.evaluate(z)
        J = sp.csc_matrix(jac(z)[nlp.n_f :][:, free])
        term_size = np.asarray(abs(J) @ np.abs(z[free])).ravel() + np.abs(g) + 1e-300
        relative = float(np.max(np.abs(g) / np.maximum(term_size, 1.0), initial=0.0))
        if relative <= tolerance or relative >= previous / 2:
            iterations -= 1
            break
        previous = relative
        z[free] -= spla.spsolve(J, g)
    _, g = nlp.evaluate(z)
    J = sp.csc_matrix(jac(z)[nlp.n_f :][:, free])
    term_size = np.asarray(abs(J) @ np.abs(z[free])).ravel() + np.abs(g)
    relative = float(np.max(np.abs(g) / np.maximum(term_size, 1.0), initial=0.0))
    residual_norm = float(np.max(np.abs(g), initial=0.0))
    success = relative <= max(tolerance, 1e-10)
    raw = RawResult(
        z,
        success,
        "converged" if success else "newton_not_converged",
        f"Newton: residual {residual_norm:.3g} (relative {relative:.3g}) after {iterations} iterations",
        iterations,
    )
    raw.y = z  # unscaled NLP: y == z
    solution = _solution(
        sim_problem, transcription, nlp, raw, "scipy", "newton", time.perf_counter() - start, 0.0, formulation_options
    )
    # a square system is solved when Newton's relative residual is at round-off, whatever the
    # absolute size of rows with 1/h^2 factors
    solution.success, solution.status = raw.success, raw.status
    return solution
