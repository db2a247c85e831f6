"""The comparison harness: one problem, every formulation, every backend; one row per solve (the
comparison table of the report's Section 8).

:func:`compare` solves a problem (a registered example by name, e.g. ``"suspension"``, or a
:class:`~dynopt_lite.Problem`) with each formulation on each backend and returns one
:class:`Comparison`: its ``rows`` (one frozen :class:`~dynopt_lite.rows.Row` per solve: status, cost,
design, effort, the re-simulation and its ``verified`` verdict; entries in :mod:`dynopt_lite.rows`),
its ``solutions`` and the checkpoint files it ``reused``. A Comparison is a sequence of its rows, prints
as the aligned text tables and renders in a notebook as an HTML table with units in its header
(:mod:`dynopt_lite.report`). Progress reaches a ``progress`` callback as event objects
(:mod:`dynopt_lite.events`).

What the harness knows about an example (builder, default grid, initial guess, formulation and
solver options, verification, limits, units, extra row keys) comes from its record in
:mod:`dynopt_lite.examples.registry`; the text tables, CSV, JSON and figures are in
:mod:`dynopt_lite.report` (re-exported here). With ``checkpoint=DIR`` every finished row is stored in
DIR as it completes (atomically, :mod:`dynopt_lite.checkpoint`) and a rerun with the same arguments
reuses it (:func:`row_key`). Warnings raised by a solve (a grid too coarse for the model's fastest
mode, say) name the line of the caller's code that started the comparison.

Every IPOPT solve here gets ``ipopt.bound_relax_factor = 0`` (:data:`SOLVER_OPTIONS`): IPOPT otherwise
relaxes each bound by a small amount in the solver's scaled units, which with the automatic scaling of
:mod:`dynopt_lite.nlp` lets the min-max bound slip below the peak at the grid points on fine grids.
Measurements of the harness on the benchmarks are in ``benchmarks/README.md``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np

from .checkpoint import ROW_FORMAT, Checkpoint
from .comparison import Comparison, column_units, sparsity_patterns
from .events import Event, RowReused, SolveFinished, SolveStarted
from .examples import EXAMPLES, example_of, get_example
from .formulations import FORMULATIONS, applicable_formulations, default_solver, formulation_entry
from .problem import Problem
from .report import (
    flatten_row,
    format_diagnostics,
    format_html,
    format_table,
    reference_row,
    worst_violation,
    write_csv,
    write_json,
    write_report,
)
from .rows import (
    ROW_KEYS,
    VERIFICATION_TOLERANCE,
    Row,
    diagnostics_entry,
    judge_verification,
    verification_entry,
)
from .solvers import SOLVER_OPTIONS, SOLVERS
from .validation import check_choice, check_nodes, node_times

BACKENDS = tuple(SOLVERS)
# SOLVER_OPTIONS (imported above): the solver classes' defaults, given to every solve with that solver
# and recorded in the rows (override with ``options``; an example's record may replace them).

__all__ = [
    "ROW_KEYS",
    "BACKENDS",
    "SOLVER_OPTIONS",
    "VERIFICATION_TOLERANCE",
    "Comparison",
    "Row",
    "compare",
    "solve_row",
    "row_key",
    "sparsity_patterns",
    "column_units",
    "get_problem",
    "registered_name",
    "default_nodes",
    "default_formulations",
    "parse_names",
    "verification_entry",
    "judge_verification",
    "diagnostics_entry",
    "format_table",
    "format_html",
    "format_diagnostics",
    "flatten_row",
    "write_csv",
    "write_json",
    "write_report",
    "reference_row",
    "worst_violation",
]


# -- problems and their columns -------------------------------------------------------------------------------------
def get_problem(name: str, **overrides) -> Problem:
    """The problem of the registered example ``name``, built with ``overrides`` (builder keywords)."""
    return get_example(name).build(**overrides)


def registered_name(problem) -> str | None:
    """The registry name of a problem (a name, or a Problem by its exact name), or None."""
    example = example_of(problem)
    return example.name if example is not None else None


def default_nodes(problem) -> int:
    """The default grid of a registered example (by name or Problem), else 101."""
    example = example_of(problem)
    return example.default_nodes if example is not None else 101


def default_formulations(problem) -> list[str]:
    """The formulations that apply to the problem (:func:`dynopt_lite.formulations.applicable_formulations`)."""
    if isinstance(problem, str):
        problem = get_problem(problem)
    return applicable_formulations(problem)


def _resolve_problem(problem, parameters: Mapping | None = None) -> tuple[Problem, str]:
    if isinstance(problem, str):
        return get_problem(problem, **dict(parameters or {})), problem
    if isinstance(problem, Problem):
        return problem, registered_name(problem) or problem.name
    names = ", ".join(map(repr, EXAMPLES))
    raise TypeError(
        f"problem must be a registered name ({names}) or a dynopt_lite Problem; got {type(problem).__name__}"
    )


def parse_names(field: str, values, allowed: Sequence[str]) -> list[str]:
    """A list of names from a sequence or a comma-separated string, each checked against ``allowed``
    and given once (a repeated name is a ValueError naming it)."""
    if isinstance(values, str):
        values = [v.strip() for v in values.split(",") if v.strip()]
    values = list(values)
    if not values:
        raise ValueError(f"{field}: give at least one of {', '.join(map(repr, allowed))}")
    for value in values:
        check_choice(field.removesuffix("s"), value, allowed)
    repeated = next((v for i, v in enumerate(values) if v in values[:i]), None)
    if repeated is not None:
        raise ValueError(f"{field}: {repeated!r} is given more than once; name each once")
    return values


def _settings(
    name: str, formulation: str, solver: str, options: Mapping | None, formulation_options: Mapping | None
) -> tuple[dict, dict]:
    """(solver options, formulation options) of one solve: the example's defaults (or
    :data:`SOLVER_OPTIONS`), then the example's options of this formulation's solver, with the
    caller's merged over them."""
    example = example_of(name)
    base = example.solver_options if example is not None and example.solver_options is not None else SOLVER_OPTIONS
    defaults = example.formulation_options.get(formulation, {}) if example is not None else {}
    own = example.formulation_solver_options.get(formulation, {}).get(solver, {}) if example is not None else {}
    return (
        {**base.get(solver, {}), **own, **dict(options or {})},
        {**defaults, **dict(formulation_options or {})},
    )


# -- one solve --------------------------------------------------------------------------------------
def solve_row(
    problem,
    formulation: str,
    backend: str = "casadi",
    nodes: int | None = None,
    solver: str | None = None,
    options: Mapping | None = None,
    formulation_options: Mapping | None = None,
    verify: bool = True,
    initial_guess=None,
    parameters: Mapping | None = None,
) -> tuple[Row, object]:
    """Solve one (formulation, backend) pair; returns ``(row, solution)``.

    ValueError and TypeError (bad input) propagate; any other failure of the solve becomes a row with
    status ``"error"`` and a message naming the exception (solution None). For a registered example
    ``initial_guess`` defaults to the example's guess, and ``options`` and ``formulation_options`` are
    merged over the example's defaults. ``parameters`` (builder keywords) build the problem when it
    is given by name, and are recorded in the row.
    """
    from .api import solve

    problem, name = _resolve_problem(problem, parameters)
    nodes = grid_of(problem, default_nodes(name) if nodes is None else nodes)
    check_choice("formulation", formulation, FORMULATIONS)
    check_choice("backend", backend, SOLVERS)
    solver = default_solver(formulation, backend) if solver is None else solver
    check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    opts, formulation_options = _settings(name, formulation, solver, options, formulation_options)
    example = example_of(name)
    if (
        initial_guess is None
        and example is not None
        and example.initial_guess is not None
        and formulation_entry(formulation).takes_trajectory(problem)
    ):
        initial_guess = example.initial_guess(problem)
    extra = {} if initial_guess is None else {"initial_guess": initial_guess}
    try:
        solution = solve(
            problem,
            formulation,
            nodes=nodes,
            backend=backend,
            solver=solver,
            formulation_options=formulation_options or None,
            **extra,
            **opts,
        )
    except (ValueError, TypeError) as err:
        if isinstance(err, np.linalg.LinAlgError):
            return Row.from_error(err, name, formulation, backend, solver, check_nodes(nodes), parameters), None
        raise
    except Exception as err:  # noqa: BLE001 - one failed solve must not lose the whole table
        return Row.from_error(err, name, formulation, backend, solver, check_nodes(nodes), parameters), None
    return Row.from_solution(solution, name, verify=verify, parameters=parameters), solution


def grid_of(problem, nodes):
    """``nodes`` checked: an int (uniform grid points) as it is, an array of times as the validated
    times (:func:`dynopt_lite.validation.node_times`), so a non-uniform grid reaches the solve."""
    if np.ndim(nodes) == 0 or isinstance(nodes, str):
        return check_nodes(nodes)
    return node_times(nodes, problem.horizon)


# -- resuming an interrupted comparison ---------------------------------------------------------------
def row_key(
    problem_name: str,
    parameters: Mapping | None,
    nodes: int,
    formulation: str,
    backend: str,
    solver: str,
    options: Mapping | None = None,
    formulation_options: Mapping | None = None,
    verify: bool = True,
) -> dict:
    """What a row depends on, as JSON types: the key under which a checkpoint stores it. The options
    are the ones the solve gets (the example's defaults merged with the caller's)."""
    opts, fopts = _settings(problem_name, formulation, solver, options, formulation_options)
    key = {
        "format": ROW_FORMAT,
        "problem": problem_name,
        "parameters": dict(parameters or {}),
        "nodes": check_nodes(nodes),
        **({} if np.ndim(nodes) == 0 else {"grid": [float(t) for t in np.asarray(nodes, dtype=float)]}),
        "formulation": formulation,
        "backend": backend,
        "solver": solver,
        "options": opts,
        "formulation_options": fopts,
        "verify": bool(verify),
    }
    return json.loads(json.dumps(key, sort_keys=True, default=str))


def compare(
    problem="suspension",
    nodes: int | None = None,
    formulations: Iterable[str] | str | None = None,
    backends: Iterable[str] | str = BACKENDS,
    progress: Callable[[Event], None] | None = None,
    solvers: Mapping[str, str] | None = None,
    options: Mapping[str, Mapping] | None = None,
    parameters: Mapping | None = None,
    checkpoint=None,
) -> Comparison:
    """Solve ``problem`` with every formulation on every backend; one row per solve.

    Parameters
    ----------
    problem : str or Problem
        A registered example's name (``"suspension"``) or a Problem.
    nodes : int, optional
        Grid points N + 1 (default: the example's default grid, :func:`default_nodes`).
    formulations, backends : sequence of str or comma-separated str
        Each name at most once. Default: every formulation that applies to the problem
        (:func:`default_formulations`) on both backends (SciPy's trust-constr is slow on the suspension).
    progress : callable(Event), optional
        Called with a :class:`~dynopt_lite.events.SolveStarted` before and a
        :class:`~dynopt_lite.events.SolveFinished` after every solve, a
        :class:`~dynopt_lite.events.RowReused` for a row taken from ``checkpoint``; ``str(event)`` is
        a one-line message ``[i/n] ...`` (so ``progress=print`` prints the lines).
    solvers : mapping backend -> solver, optional
        Instead of :func:`dynopt_lite.formulations.default_solver` (e.g. ``{"scipy": "slsqp"}``).
    options : mapping solver -> options, optional
        Extra solver options, merged over :data:`SOLVER_OPTIONS` (e.g. ``{"ipopt": {"ipopt.max_iter": 200}}``).
    parameters : mapping, optional
        Builder keywords: they build the problem when it is given by name, and are recorded in every
        row and its checkpoint key (give them with a Problem you built, so that a checkpoint tells
        problems of different parameters apart).
    checkpoint : str or Path, optional
        A folder where every finished row is stored as soon as it completes (atomically: a temporary
        file renamed into place), and from which a rerun with the same arguments (:func:`row_key`) takes
        the rows already finished instead of solving them again (rows that raised are solved again).

    Returns
    -------
    Comparison
        The rows, their solutions and the reused checkpoint files.
    """
    problem, name = _resolve_problem(problem, parameters)
    nodes = grid_of(problem, default_nodes(name) if nodes is None else nodes)
    formulations = parse_names(
        "formulations", default_formulations(problem) if formulations is None else formulations, FORMULATIONS
    )
    backends = parse_names("backends", backends, BACKENDS)
    solvers = dict(solvers or {})
    for backend, solver in solvers.items():
        check_choice("backend", backend, BACKENDS)
        check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    if progress is not None and not callable(progress):
        raise TypeError(
            f"progress must be a callable taking one event (dynopt_lite.events); got {type(progress).__name__}"
        )
    tell = progress or (lambda event: None)
    store = Checkpoint(checkpoint) if checkpoint is not None else None
    rows, solutions, reused = [], [], []
    total = len(formulations) * len(backends)
    pairs = [(formulation, backend) for formulation in formulations for backend in backends]
    for index, (formulation, backend) in enumerate(pairs, start=1):
        solver = solvers.get(backend) or default_solver(formulation, backend)
        extra = (options or {}).get(solver)
        key = row_key(name, parameters, nodes, formulation, backend, solver, extra) if store else None
        stored = store.load(key, problem) if store else None
        if stored is not None:
            row, solution = stored
            reused.append(store.path(key))
            tell(RowReused(index, total, row, store.path(key)))
        else:
            tell(SolveStarted(index, total, name, formulation, backend, solver, check_nodes(nodes)))
            start = time.perf_counter()
            row, solution = solve_row(problem, formulation, backend, nodes, solver, extra, parameters=parameters)
            if store:
                store.save(key, row, solution)
            tell(SolveFinished(index, total, row, time.perf_counter() - start))
        rows.append(row)
        solutions.append(solution)
    example = example_of(name)
    limits = example.group_limits(problem) if example is not None and example.group_limits is not None else None
    return Comparison(tuple(rows), tuple(solutions), tuple(reused), problem, limits, column_units(problem))
