"""The entry points: :func:`solve` (design optimization) and :func:`simulate_formulation`
(simulation by optimization: the design fixed and no cost, each simultaneous formulation is a square
system whose solution is the response, the report's point (iii))."""

from __future__ import annotations

from .formulations import check_formulation_options, formulation_entry, formulations_with, option_names
from .gridcheck import check_grid
from .problem import Problem
from .refine import MAX_NODES, MAX_ROUNDS, refine
from .results import Solution
from .session import Session
from .solvers import solver_table
from .solvers.casadi_backend import IPOPT
from .validation import check_choice, check_finite_scalar, check_int

#: IPOPT's warm-start barrier parameter (the IPOPT solver class's): see :mod:`dynopt_lite.solvers`
WARM_START_MU_INIT = IPOPT.warm_start_options["ipopt.mu_init"]


def formulation_option_names(formulation: str) -> tuple[str, ...]:
    """The options formulation ``formulation`` takes (``formulation_options`` keys), read from the
    signature of its registry entry's constructor."""
    return option_names(formulation)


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
    mesh_tolerance: float | None = None,
    mesh_max_rounds: int = MAX_ROUNDS,
    mesh_max_nodes: int = MAX_NODES,
    **options,
) -> Solution:
    """Solve a dynamic response optimization problem: one :class:`dynopt_lite.session.Session` and
    one solve (with ``mesh_tolerance``, then the rounds of :func:`dynopt_lite.refine.refine`).

    Every formulation takes the same path: its registry entry
    (:func:`dynopt_lite.formulations.formulation_entry`) builds the formulation on the grid and the
    NLP-like object the solver runs on (scaled by :func:`dynopt_lite.nlp.choose_scaling`), the solver
    class of the registry (:mod:`dynopt_lite.solvers.registry`) builds and runs, and one builder
    makes the Solution. Before anything large is allocated the grid is checked
    (:func:`dynopt_lite.gridcheck.check_grid`): a ValueError when its estimated memory exceeds what
    the machine has available, a UserWarning when it is too coarse for the model's fastest mode.

    Parameters
    ----------
    problem : Problem
    formulation : str
        One of :data:`dynopt_lite.formulations.FORMULATIONS`.
    nodes : int or array
        Number of grid points N + 1 (uniform), or the grid: increasing times from 0 to T, s.
    backend : {"casadi", "scipy"}
    solver : str, optional
        One of the backend's solvers (the list below, from the registry). Default (one rule for every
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
    mesh_tolerance : float, optional
        Refine the grid until every interval's relative local error estimate is at most this (> 0):
        :func:`dynopt_lite.refine.refine` from this solve, at most ``mesh_max_rounds`` re-solves and
        ``mesh_max_nodes`` grid points; the Solution's ``refinement`` holds the rounds and the status.
        With a free horizon the rounds refine at the first solve's T, and a last solve frees T on the
        refined grid's fractions.
    **options
        Passed to the solver (CasADi option names such as ``"ipopt.max_iter"``, or SciPy's
        ``maxiter``), over the formulation's solver defaults (its entry's ``solver_defaults``) and
        the solver class's (``ipopt.bound_relax_factor = 0`` for IPOPT: the bounds as given), the
        same defaults the harness and the command line use.
    """
    if mesh_tolerance is not None:
        mesh_tolerance = check_finite_scalar(
            "mesh_tolerance (the largest relative local error per interval)", mesh_tolerance, positive=True
        )
    session = Session(
        problem,
        formulation,
        nodes,
        backend,
        solver,
        initial_guess=initial_guess,
        scaling=scaling,
        verbose=verbose,
        formulation_options=formulation_options,
        **options,
    )
    solution = session.solve()
    if mesh_tolerance is None:
        return solution
    refined = refine(
        solution,
        mesh_tolerance,
        mesh_max_rounds,
        mesh_max_nodes,
        initial_guess=initial_guess,
        scaling=scaling,
        verbose=verbose,
        **options,
    )
    if problem.free_horizon is None or not refined.success:
        return refined
    # the rounds refine the grid at the first solve's T (its Solution's problem is fixed there); the
    # free horizon is then solved on the refined grid's fractions, warm from the last round
    final = Session(
        problem,
        formulation,
        refined.t / refined.t[-1],
        backend,
        solver,
        initial_guess=refined,
        scaling=scaling,
        verbose=verbose,
        formulation_options=formulation_options,
        **options,
    ).solve()
    final.refinement = refined.refinement
    return final


solve.__doc__ = (
    (solve.__doc__ or "").rstrip()
    + "\n\n    Solvers of each backend (the first one the default)::\n\n"
    + "\n".join("        " + line for line in solver_table().splitlines())
    + "\n"
)


def transcribe(problem: Problem, formulation: str = "tr", nodes: int = 101, **formulation_options):
    """The Transcription of ``problem`` by a simultaneous formulation: its layout, constraint groups,
    ``evaluate(z)``, ``constraint_values(z)``, ``jacobian(z)`` and ``jacobian_blocks()``."""
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    check_choice("formulation", formulation, formulations_with("simultaneous"))
    check_formulation_options(formulation, formulation_options)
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

    The design is fixed at the problem's starting design; the forces at its starting forces (and a
    free horizon at its start). The
    defects and boundary conditions form a square nonlinear system in the trajectory variables,
    solved by Newton's method (:class:`dynopt_lite.solvers.newton.Newton`) with an exact sparse
    Jacobian and a sparse direct solve, until the residual relative to the size of the equations'
    terms is below ``tolerance`` or stagnates (success needs at most 1e-10).
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    check_choice("formulation", formulation, formulations_with("simultaneous"))
    check_formulation_options(formulation, formulation_options)
    tolerance = check_finite_scalar("tolerance (Newton's relative residual)", tolerance, positive=True)
    max_iterations = check_int("max_iterations (Newton iterations)", max_iterations, 1)
    sim_problem = problem.replace(cost=None, path_constraints=(), design_constraints=())
    session = Session(
        sim_problem,
        formulation,
        nodes,
        "scipy",
        "newton",
        initial_guess="interpolation",
        scaling=False,
        formulation_options=formulation_options,
        hold={
            "design": None,
            "horizon": None,  # a free horizon is held at its start: a simulation has a given duration
            **dict.fromkeys(("u", "u_mid"), problem.force_start if problem.model.nu else None),
        },
        kind="square",
        tolerance=tolerance,
        max_iterations=max_iterations,
    )
    return session.solve()
