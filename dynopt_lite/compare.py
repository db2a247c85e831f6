"""The comparison harness: one problem, every formulation, every backend; one row per solve (the
comparison table of the report's Section 8).

:func:`compare` solves a problem (a registered example by name, e.g. ``"suspension"``, or a
:class:`~dynopt_lite.Problem`) with each formulation on each backend and returns one *row* per solve:
a dict of JSON types with

    formulation, backend, solver, nodes, status, success, cost, design (name -> SI value),
    iterations, wall_time_s, n_variables, n_equality, n_inequality, jac_nnz,
    verification: {<peak key>: true peak, max_violation: {group -> worst violation, SI}}

plus ``problem``, ``parameters`` (the builder keywords the problem was made with, when known),
``message``, ``build_time_s``, ``diagnostics``, ``verified`` and ``verification_reason``.

* ``verification`` is the a-posteriori check of :meth:`Solution.verify`: the optimal design (and
  forces) re-simulated with a tight-tolerance integrator, its true peak and the worst violation of
  each constraint group between the grid points (0 when satisfied). A registered example may give its
  own check instead (its record's ``verification``, e.g. the arm's windowed re-simulation).
* ``verified`` judges that check against the example's group limits (:func:`judge_verification`):
  False when some group's re-simulated violation exceeds :data:`VERIFICATION_TOLERANCE` times its
  limit (a grid too coarse for the dynamics, say), True when none does, None when there is nothing to
  judge (no limits, or no re-simulation); ``verification_reason`` says which group and by how much.
* ``diagnostics`` lists, for a failed solve, the worst-violated constraint groups at the grid points:
  ``[{"group", "time_s", "violation"}]`` (SI; time None for untimed groups), largest first
  (:func:`diagnostics_entry`; empty for a successful solve).

What the harness knows about an example (builder, default grid, initial guess, formulation and
solver options, verification, limits, extra row keys) comes from its record in
:mod:`dynopt_lite.examples.registry`; the text tables, CSV, JSON and figures are in
:mod:`dynopt_lite.report` (re-exported here). With ``checkpoint=DIR`` every finished row is stored in
DIR as it completes (atomically) and a rerun with the same arguments reuses it (:func:`row_key`).

Every IPOPT solve here gets ``ipopt.bound_relax_factor = 0`` (:data:`SOLVER_OPTIONS`): IPOPT otherwise
relaxes each bound by a small amount in the solver's scaled units, which with the automatic scaling of
:mod:`dynopt_lite.nlp` lets the min-max bound slip below the peak at the grid points on fine grids.
Measurements of the harness on the benchmarks are in ``benchmarks/README.md``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .examples import EXAMPLES, example_of, get_example
from .formulations import FORMULATIONS, applicable_formulations, default_solver, formulation_entry
from .problem import Problem
from .report import (
    flatten_row,
    format_diagnostics,
    format_table,
    reference_row,
    worst_violation,
    write_csv,
    write_json,
    write_report,
)
from .solvers import SOLVERS
from .validation import check_choice, check_nodes

#: Keys of every row, in table order (besides ``problem``, ``parameters``, ``message``, ``build_time_s``,
#: ``diagnostics``, ``verified`` and ``verification_reason``).
ROW_KEYS = (
    "formulation",
    "backend",
    "solver",
    "nodes",
    "status",
    "success",
    "cost",
    "design",
    "iterations",
    "wall_time_s",
    "n_variables",
    "n_equality",
    "n_inequality",
    "jac_nnz",
    "verification",
)
BACKENDS = tuple(SOLVERS)
#: Options given to every solve with that solver (override with ``options``; an example's record may
#: replace them).
SOLVER_OPTIONS = {"ipopt": {"ipopt.bound_relax_factor": 0.0}}
#: A row is unverified when a group's re-simulated violation exceeds this fraction of the group's limit.
#: Chosen from the measured default-grid rows (benchmarks/README.md, "Verification tolerance"): well
#: above the worst of every formulation there, well below what an under-resolved grid gives.
VERIFICATION_TOLERANCE = 0.05
#: Format tag of the stored rows of a checkpoint directory.
ROW_FORMAT = "dynopt_lite.row/1"

__all__ = [
    "ROW_KEYS",
    "BACKENDS",
    "SOLVER_OPTIONS",
    "VERIFICATION_TOLERANCE",
    "compare",
    "solve_row",
    "row_from_solution",
    "row_key",
    "error_row",
    "Checkpoint",
    "get_problem",
    "registered_name",
    "default_nodes",
    "default_formulations",
    "parse_names",
    "verification_entry",
    "judge_verification",
    "diagnostics_entry",
    "format_table",
    "format_diagnostics",
    "flatten_row",
    "write_csv",
    "write_json",
    "write_report",
    "reference_row",
    "worst_violation",
]


# -- problems -------------------------------------------------------------------------------------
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


# -- rows -----------------------------------------------------------------------------------------
def _json_number(value):
    """A float for JSON, None when missing or not finite (JSON has no NaN)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def verification_entry(solution, peak_key: str = "peak") -> dict:
    """The a-posteriori check of a Solution as JSON types: ``{peak_key: true peak, "max_violation":
    {group: worst violation (SI, 0 when satisfied)}}`` for the problem's path, design, peak and
    boundary-condition groups (the initial state, which the re-simulation imposes, left out)."""
    check = solution.verify()
    violations = {name: _json_number(value) for name, value in check.max_violation.items() if name != "initial_state"}
    return {peak_key: _json_number(check.peak), "max_violation": violations}


def judge_verification(
    verification: Mapping | None, limits: Mapping | None, tolerance: float = VERIFICATION_TOLERANCE
) -> tuple[bool | None, str]:
    """The verdict on a row's re-simulation: ``(verified, reason)``.

    ``verified`` is False when a group of ``limits`` (group -> limit, SI) has a re-simulated violation
    above ``tolerance`` times its limit, True when none has, None when there is nothing to judge (no
    limits or no verification). ``reason`` names the worst group and its violation in per cent of
    its limit."""
    if not verification:
        return None, "not re-simulated"
    if not limits:
        return None, "no group limits to judge the re-simulation against"
    violations = verification.get("max_violation") or {}
    fractions = {
        group: (violations.get(group) or 0.0) / limit
        for group, limit in limits.items()
        if limit and math.isfinite(limit) and group in violations
    }
    if not fractions:
        return None, "the re-simulation reports none of the limited groups"
    worst = max(fractions, key=fractions.get)
    share = f"{worst} by {100 * fractions[worst]:.3g} % of its limit (tolerance {100 * tolerance:g} %)"
    if fractions[worst] > tolerance:
        over = sum(fraction > tolerance for fraction in fractions.values())
        return False, (
            f"the re-simulation violates {share}" + (f"; {over} groups beyond the tolerance" if over > 1 else "")
        )
    if fractions[worst] == 0:
        return True, "the re-simulation violates no limited group"
    return True, f"the re-simulation violates at worst {share}"


def row_from_solution(
    solution, problem_name: str | None = None, verify: bool = True, parameters: Mapping | None = None
) -> dict:
    """One row of the comparison table from a Solution (see the module docstring)."""
    stats = solution.stats
    example = example_of(problem_name) if problem_name is not None else example_of(solution.problem)
    name = (
        problem_name
        if problem_name is not None
        else (example.name if example is not None else getattr(solution.problem, "name", None))
    )
    row = {
        "problem": name,
        "parameters": dict(parameters or {}),
        "formulation": solution.formulation,
        "backend": solution.backend,
        "solver": solution.solver,
        "nodes": int(solution.nodes),
        "status": str(solution.status),
        "success": bool(solution.success),
        "cost": _json_number(solution.cost),
        "design": {k: _json_number(v) for k, v in solution.design.items()},
        "iterations": int(stats["iterations"]) if stats.get("iterations") is not None else None,
        "wall_time_s": _json_number(stats.get("wall_time_s")),
        "build_time_s": _json_number(stats.get("build_time_s")),
        "n_variables": int(stats["n_variables"]),
        "n_equality": int(stats["n_equality"]),
        "n_inequality": int(stats["n_inequality"]),
        "jac_nnz": int(stats["jac_nnz"]),
        "message": str(solution.message),
        "verification": None,
        "diagnostics": diagnostics_entry(solution),
    }
    if solution.formulation_options:
        row["formulation_options"] = dict(solution.formulation_options)
    row.update(dict.fromkeys(example.extra_row_keys if example is not None else ()))
    verified, reason = None, "not re-simulated"
    if verify:
        try:
            if example is not None and example.verification is not None:
                row.update(example.verification(solution))
            else:
                row["verification"] = verification_entry(solution, example.peak_key if example else "peak")
            limits = example.group_limits(solution.problem) if example and example.group_limits else None
            verified, reason = judge_verification(row["verification"], limits)
        except Exception as err:  # noqa: BLE001 - a failed re-simulation is reported, not raised
            row["message"] += f"; verification failed: {type(err).__name__}: {err}"
            verified, reason = False, f"the re-simulation failed: {type(err).__name__}: {err}"
    row["verified"], row["verification_reason"] = verified, reason
    return row


def diagnostics_entry(solution, count: int = 5) -> list[dict]:
    """The worst-violated constraint groups at the grid points of a failed solve, as JSON types:
    up to ``count`` entries ``{"group", "time_s", "violation"}`` (SI units of the group; ``time_s``
    None for untimed groups such as boundary conditions), largest first, from
    :meth:`Solution.worst_violations` (the grid check of :mod:`dynopt_lite.feasibility`). Empty for a
    successful solve; round-off amounts (:data:`dynopt_lite.feasibility.NEGLIGIBLE_VIOLATION`) are left
    out by ``worst_violations``, the rule of the failure messages."""
    if solution.success:
        return []
    return [
        {"group": str(group), "time_s": _json_number(time_s), "violation": _json_number(amount)}
        for group, amount, time_s in solution.worst_violations(count)
    ]


def _error_row(problem_name, parameters, formulation, backend, solver, nodes, err: BaseException) -> dict:
    where = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
    location = f" ({Path(where.filename).name}:{where.lineno})" if where else ""
    example = example_of(problem_name)
    return {
        "problem": problem_name,
        "parameters": dict(parameters or {}),
        "formulation": formulation,
        "backend": backend,
        "solver": solver,
        "nodes": nodes,
        "status": "error",
        "success": False,
        "cost": None,
        "design": {},
        "iterations": None,
        "wall_time_s": None,
        "build_time_s": None,
        "n_variables": None,
        "n_equality": None,
        "n_inequality": None,
        "jac_nnz": None,
        "message": f"{type(err).__name__}: {err}{location}",
        "verification": None,
        "diagnostics": [],
        "verified": None,
        "verification_reason": "not re-simulated (the solve raised)",
        **dict.fromkeys(example.extra_row_keys if example is not None else ()),
    }


def _settings(
    name: str, formulation: str, solver: str, options: Mapping | None, formulation_options: Mapping | None
) -> tuple[dict, dict]:
    """(solver options, formulation options) of one solve: the example's defaults (or
    :data:`SOLVER_OPTIONS`) with the caller's merged over them."""
    example = example_of(name)
    base = example.solver_options if example is not None and example.solver_options is not None else SOLVER_OPTIONS
    defaults = example.formulation_options.get(formulation, {}) if example is not None else {}
    return ({**base.get(solver, {}), **dict(options or {})}, {**defaults, **dict(formulation_options or {})})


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
):
    """Solve one (formulation, backend) pair; returns ``(row, solution)``.

    ValueError and TypeError (bad input) propagate; any other failure of the solve becomes a row with
    status ``"error"`` and a message naming the exception (solution None). For a registered example
    ``initial_guess`` defaults to the example's guess, and ``options`` and ``formulation_options`` are
    merged over the example's defaults. ``parameters`` (builder keywords) build the problem when it
    is given by name, and are recorded in the row.
    """
    from .api import solve

    problem, name = _resolve_problem(problem, parameters)
    nodes = check_nodes(default_nodes(name) if nodes is None else nodes)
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
        and formulation_entry(formulation).trajectory_guess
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
            return _error_row(name, parameters, formulation, backend, solver, nodes, err), None
        raise
    except Exception as err:  # noqa: BLE001 - one failed solve must not lose the whole table
        return _error_row(name, parameters, formulation, backend, solver, nodes, err), None
    return row_from_solution(solution, name, verify=verify, parameters=parameters), solution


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
        "nodes": int(nodes),
        "formulation": formulation,
        "backend": backend,
        "solver": solver,
        "options": opts,
        "formulation_options": fopts,
        "verify": bool(verify),
    }
    return json.loads(json.dumps(key, sort_keys=True, default=str))


def _write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write(temporary path)`` in ``path``'s folder, then rename it to ``path`` (all or nothing)."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".partial-", suffix=path.suffix)
    os.close(handle)
    try:
        write(Path(temporary))
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class _Checkpoint:
    """The finished rows of a comparison in a folder: ``row_<formulation>_<backend>_<digest>.json`` (the
    key and the row) and, next to it, the ``.npz`` of its Solution (:func:`dynopt_lite.io.save_solution`).
    The digest is a hash of :func:`row_key`, so rows of other arguments never match."""

    def __init__(self, directory):
        self.directory = Path(directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ValueError(f"checkpoint: cannot create the folder {self.directory}: {err.strerror or err}") from None

    def path(self, key: Mapping) -> Path:
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        return self.directory / f"row_{key['formulation']}_{key['backend']}_{digest}.json"

    def load(self, key: Mapping, problem: Problem):
        """``(row, solution or None)`` stored under ``key``, or None (never stored, or a failed solve that
        raised, which is tried again)."""
        from .io import load_solution

        path = self.path(key)
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(stored, dict) or stored.get("key") != key or stored.get("row", {}).get("status") == "error":
            return None
        npz = path.with_suffix(".npz")
        try:
            solution = load_solution(npz, problem) if npz.is_file() else None
        except (OSError, ValueError):
            return None  # an unreadable solution file: solve the row again
        return stored["row"], solution

    def save(self, key: Mapping, row: Mapping, solution) -> Path:
        """Store a finished row (and its Solution) atomically: the solution first, then the row file,
        whose presence marks the row finished."""
        from .io import save_solution

        path = self.path(key)
        if solution is not None:
            _write_atomically(path.with_suffix(".npz"), lambda temporary: save_solution(solution, temporary))
        text = json.dumps({"key": key, "row": row}, indent=1, allow_nan=False)
        _write_atomically(path, lambda temporary: temporary.write_text(text))
        return path


#: Public names of the row builder of a raised solve and of the checkpoint folder, for the parameter
#: studies (:mod:`dynopt_lite.studies`), which store their rows the same way.
error_row = _error_row
Checkpoint = _Checkpoint


def compare(
    problem="suspension",
    nodes: int | None = None,
    formulations: Iterable[str] | str | None = None,
    backends: Iterable[str] | str = BACKENDS,
    progress: Callable[[str], None] | None = None,
    solvers: Mapping[str, str] | None = None,
    options: Mapping[str, Mapping] | None = None,
    solutions: list | None = None,
    parameters: Mapping | None = None,
    checkpoint=None,
    reused: list | None = None,
) -> list[dict]:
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
    progress : callable(str), optional
        Called with a one-line message ``[i/n] ...`` before and after every solve (once for a reused row).
    solvers : mapping backend -> solver, optional
        Instead of :func:`dynopt_lite.formulations.default_solver` (e.g. ``{"scipy": "slsqp"}``).
    options : mapping solver -> options, optional
        Extra solver options, merged over :data:`SOLVER_OPTIONS` (e.g. ``{"ipopt": {"ipopt.max_iter": 200}}``).
    solutions : list, optional
        If given, the Solution of every row (None for failed ones) is appended to it.
    parameters : mapping, optional
        Builder keywords: they build the problem when it is given by name, and are recorded in every
        row and its checkpoint key (give them with a Problem you built, so that a checkpoint tells
        problems of different parameters apart).
    checkpoint : str or Path, optional
        A folder where every finished row is stored as soon as it completes (atomically: a temporary
        file renamed into place), and from which a rerun with the same arguments (:func:`row_key`) takes
        the rows already finished instead of solving them again (rows that raised are solved again).
    reused : list, optional
        If given, the stored path of every row taken from ``checkpoint`` is appended to it.

    Returns
    -------
    list of dict
        Rows in the order formulation-major, backend-minor (see the module docstring for the keys).
    """
    problem, name = _resolve_problem(problem, parameters)
    nodes = check_nodes(default_nodes(name) if nodes is None else nodes)
    formulations = parse_names(
        "formulations", default_formulations(problem) if formulations is None else formulations, FORMULATIONS
    )
    backends = parse_names("backends", backends, BACKENDS)
    solvers = dict(solvers or {})
    for backend, solver in solvers.items():
        check_choice("backend", backend, BACKENDS)
        check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable taking one string; got {type(progress).__name__}")
    say = progress or (lambda message: None)
    store = _Checkpoint(checkpoint) if checkpoint is not None else None
    rows, total, count = [], len(formulations) * len(backends), 0
    for formulation in formulations:
        for backend in backends:
            count += 1
            solver = solvers.get(backend) or default_solver(formulation, backend)
            extra = (options or {}).get(solver)
            key = row_key(name, parameters, nodes, formulation, backend, solver, extra) if store else None
            stored = store.load(key, problem) if store else None
            if stored is not None:
                row, solution = stored
                if reused is not None:
                    reused.append(store.path(key))
                say(
                    f"[{count}/{total}] {formulation} on {backend}: {row['status']}, reused the finished row "
                    f"{store.path(key).name}"
                )
            else:
                say(f"[{count}/{total}] {name}: {formulation} on {backend} ({solver}), {nodes} nodes ...")
                start = time.perf_counter()
                row, solution = solve_row(problem, formulation, backend, nodes, solver, extra, parameters=parameters)
                if store:
                    store.save(key, row, solution)
                say(
                    f"[{count}/{total}] {formulation} on {backend}: {row['status']}"
                    + (f", cost {row['cost']:.6g}" if row["cost"] is not None else "")
                    + (", not verified" if row.get("verified") is False else "")
                    + f" ({time.perf_counter() - start:.1f} s with set-up and re-simulation)"
                )
            rows.append(row)
            if solutions is not None:
                solutions.append(solution)
    return rows
