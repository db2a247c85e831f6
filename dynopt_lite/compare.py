"""One benchmark, every formulation, every backend: the comparison table of the report's Section 8.

:func:`compare` solves a problem (by name, e.g. ``"suspension"``, or a :class:`~dynopt_lite.Problem`)
with each formulation on each backend and returns one *row* per solve: a dict of JSON types with

    formulation, backend, solver, nodes, status, success, cost, design (name -> SI value),
    iterations, wall_time_s, n_variables, n_equality, n_inequality, jac_nnz,
    verification: {peak_seat_acceleration, max_violation: {group -> worst violation, SI}}

plus ``problem``, ``message``, ``build_time_s`` and ``diagnostics``. The verification is the
a-posteriori check of :meth:`Solution.verify`: the optimal design re-simulated with a tight-tolerance
integrator, its true peak and the worst violation of each constraint group between the grid points (0
when satisfied). ``diagnostics`` lists, for a failed solve, the worst-violated constraint groups at the
grid points: ``[{"group", "time_s", "violation"}]`` (SI; time None for groups without a time, such as
boundary conditions), largest first (:func:`diagnostics_entry`; empty for a successful solve).

Registered problems (:data:`PROBLEMS`): ``suspension``, ``arm`` (the lifting task of
:mod:`dynopt_lite.examples.arm`) and ``gait`` (the periodic step of :mod:`dynopt_lite.examples.gait`).
For the two digital-human examples the harness starts every solve from the example's
``initial_guess``, uses its ``FORMULATION_OPTIONS`` (TR and HS with accelerations as variables) and,
for the gait, its ``SOLVER_OPTIONS`` instead of :data:`SOLVER_OPTIONS`; their rows carry the example's
``verification_report`` as verification (no peak: the arm's windowed re-simulation, whose final grip
point is also the row's ``final_grip_position``, and the open-loop replay labelled ``open_loop_``; the
gait's landing error, periodicity and admissibility). Their design is ``{}``.
:func:`format_table` prints rows as aligned tables; :func:`write_csv`, :func:`write_json` and
:func:`write_report` store them (the report adds the figures of :mod:`dynopt_lite.plotting`).

Solver defaults (:func:`default_solver`): IPOPT on CasADi, trust-constr on SciPy except for the
conventional formulation, where SciPy uses SLSQP (few variables; see its module). Every IPOPT solve
here gets ``ipopt.bound_relax_factor = 0`` (:data:`SOLVER_OPTIONS`): IPOPT otherwise relaxes each
bound by 1e-8 in the solver's scaled units, and with the automatic scaling of :mod:`dynopt_lite.nlp`
that let the min-max bound of CD slip by 0.06 m/s^2 at 801 nodes (the reported cost 2.5 % below the
peak at the grid points). With the option the cost equals the grid peak; iterations and times barely
change.

Measured on the suspension with IPOPT (2 cores shared with other jobs, so times are rough): cost
in m/s^2, then iterations / seconds in the solver call; "spread" is max/min - 1 of the seven costs,
"worst re-sim" the largest re-simulated violation in per cent of its limit.

    nodes  tr      hs      cd      newmark  hermite  spline  conventional   spread  worst re-sim
    201    2.5345  2.5043  2.4723  2.5345   2.5040   2.5088  2.5345         2.5 %   6.0 % (cd, rear_tyre)
    401    2.5109  2.5049  2.4977  2.5109   2.5049   2.5066  2.5109         0.53 %  1.0 % (cd, rear_tyre)
    601    2.5133  2.5113  2.5085  2.5133   2.5113   2.5118  2.5133         0.19 %  0.47 % (cd, rear_tyre)
    801    2.5163  2.5150  2.5134  2.5163   2.5150   2.5153  2.5163         0.12 %  0.31 % (cd, rear_tyre)

    201    36/1.1  44/3.9  39/2.8  38/2.3   39/3.1   36/1.2  38/6.9
    401    41/4.4  48/9.9  46/3.0  64/6.3   54/7.6   47/3.3  50/10.6
    601    65/6.9  58/17   58/6.2  63/7.9   203/33   54/7.6  62/17
    801    61/8.0  74/23   66/7.0  72/8.7   276/25   61/6.0  55/16

    (the iteration rows were measured before the per-block variable scaling of :mod:`dynopt_lite.nlp`;
    with it, at 401 nodes: 50/2.0, 46/5.0, 45/1.2, 50/2.2, 45/5.4, 47/2.2, 50/7.8, costs unchanged
    to the digits shown)

Hence the default grid :data:`dynopt_lite.examples.suspension.DEFAULT_NODES` = 401: the coarsest of
these on which the formulations agree within 1.5 % and the re-simulation confirms every optimum
(true peaks within 0.6 % of the costs). The SciPy path is far slower here: trust-constr with exact
Hessians took 254 s for 100 iterations (not converged) of CD at 101 nodes, and 208 s (195
iterations) for TR at 81 nodes on a 1 s horizon even when started at IPOPT's optimum; SLSQP solves
the first 0.6 s at 49 nodes in 8 to 40 iterations (seconds to half a minute per formulation).
"""
from __future__ import annotations

import csv
import json
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .formulations import FORMULATIONS, applicable_formulations, default_solver, jacobian_structure
from .problem import Problem
from .solvers import SOLVERS
from .validation import check_choice, check_nodes

#: Keys of every row, in table order (besides ``problem``, ``message`` and ``build_time_s``).
ROW_KEYS = ("formulation", "backend", "solver", "nodes", "status", "success", "cost", "design", "iterations",
            "wall_time_s", "n_variables", "n_equality", "n_inequality", "jac_nnz", "verification")
BACKENDS = tuple(SOLVERS)
#: Options given to every solve with that solver (override with ``options``).
SOLVER_OPTIONS = {"ipopt": {"ipopt.bound_relax_factor": 0.0}}
#: Name of the verification's peak entry for a registered problem ("peak" for other problems).
PEAK_KEYS = {"suspension": "peak_seat_acceleration"}


def _suspension(**overrides) -> Problem:
    from .examples.suspension import suspension_problem
    return suspension_problem(**overrides)


def _suspension_nodes() -> int:
    from .examples.suspension import DEFAULT_NODES
    return DEFAULT_NODES


def _arm(**overrides) -> Problem:
    from .examples.arm import lifting_problem
    return lifting_problem(**overrides)


def _arm_nodes() -> int:
    from .examples.arm import DEFAULT_NODES
    return DEFAULT_NODES


def _gait(**overrides) -> Problem:
    from .examples.gait import step_problem
    return step_problem(**overrides)


def _gait_nodes() -> int:
    from .examples.gait import DEFAULT_NODES
    return DEFAULT_NODES


#: Benchmark problems by name: (builder, default number of grid points).
PROBLEMS: dict[str, tuple[Callable[..., Problem], Callable[[], int]]] = {
    "suspension": (_suspension, _suspension_nodes),
    "arm": (_arm, _arm_nodes),
    "gait": (_gait, _gait_nodes),
}
#: How the Problems of each registered builder are named (Problem.name, or its start), so that a
#: Problem built directly (e.g. ``lifting_problem(load_mass=5)``) is recognised as that benchmark.
PROBLEM_NAMES = {"suspension": "suspension", "arm": "arm_lifting", "gait": "gait_step_"}
#: Builder keywords the command line exposes for each problem (keyword -> unit).
PROBLEM_PARAMETERS = {"arm": {"load_mass": "kg"}, "gait": {"speed": "m/s"}}
#: Registered problems whose example module provides ``initial_guess(problem)``,
#: ``FORMULATION_OPTIONS`` (formulation -> options), ``verification_report(solution)`` (row entries,
#: including ``verification``) and optionally ``SOLVER_OPTIONS`` (solver -> options, replacing
#: :data:`SOLVER_OPTIONS`).
EXAMPLE_MODULES = {"arm": "dynopt_lite.examples.arm", "gait": "dynopt_lite.examples.gait"}
#: Row keys besides :data:`ROW_KEYS` that a problem's rows always carry (None when not computed).
EXTRA_ROW_KEYS = {"arm": ("final_grip_position",)}


def get_problem(name: str, **overrides) -> Problem:
    """The registered benchmark problem ``name`` (see :data:`PROBLEMS`)."""
    check_choice("problem", name, PROBLEMS)
    return PROBLEMS[name][0](**overrides)


def registered_name(problem) -> str | None:
    """The :data:`PROBLEMS` name of a problem (a name or a Problem, see :data:`PROBLEM_NAMES`), or None."""
    name = problem if isinstance(problem, str) else getattr(problem, "name", None)
    if not isinstance(name, str):
        return None
    if name in PROBLEMS:
        return name
    return next((key for key, prefix in PROBLEM_NAMES.items() if name.startswith(prefix)), None)


def default_nodes(problem) -> int:
    """The default grid of a registered problem (by name or Problem), else 101."""
    name = registered_name(problem)
    return PROBLEMS[name][1]() if name in PROBLEMS else 101


def default_formulations(problem) -> list[str]:
    """The formulations that apply to the problem (:func:`dynopt_lite.formulations.applicable_formulations`):
    all seven, six for the arm and the gait (no design variables)."""
    if isinstance(problem, str):
        problem = get_problem(problem)
    return applicable_formulations(problem)


def _example(name: str | None):
    """The example module of a registered problem (see :data:`EXAMPLE_MODULES`), or None."""
    if name not in EXAMPLE_MODULES:
        return None
    from importlib import import_module
    return import_module(EXAMPLE_MODULES[name])


def _resolve_problem(problem) -> tuple[Problem, str]:
    if isinstance(problem, str):
        return get_problem(problem), problem
    if isinstance(problem, Problem):
        return problem, registered_name(problem) or problem.name
    raise TypeError(f"problem must be a registered name ({', '.join(map(repr, PROBLEMS))}) or a dynopt_lite "
                    f"Problem; got {type(problem).__name__}")


def parse_names(field: str, values, allowed: Sequence[str]) -> list[str]:
    """A list of names from a sequence or a comma-separated string, each checked against ``allowed``."""
    if isinstance(values, str):
        values = [v.strip() for v in values.split(",") if v.strip()]
    values = list(values)
    if not values:
        raise ValueError(f"{field}: give at least one of {', '.join(map(repr, allowed))}")
    for value in values:
        check_choice(field[:-1] if field.endswith("s") else field, value, allowed)
    return values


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
    violations = {name: _json_number(value) for name, value in check.max_violation.items()
                  if name != "initial_state"}
    return {peak_key: _json_number(check.peak), "max_violation": violations}


def row_from_solution(solution, problem_name: str | None = None, verify: bool = True) -> dict:
    """One row of the comparison table from a Solution (see the module docstring)."""
    stats = solution.stats
    name = problem_name if problem_name is not None else (registered_name(solution.problem)
                                                          or getattr(solution.problem, "name", None))
    row = {"problem": name, "formulation": solution.formulation, "backend": solution.backend,
           "solver": solution.solver, "nodes": int(solution.nodes), "status": str(solution.status),
           "success": bool(solution.success), "cost": _json_number(solution.cost),
           "design": {k: _json_number(v) for k, v in solution.design.items()},
           "iterations": int(stats["iterations"]) if stats.get("iterations") is not None else None,
           "wall_time_s": _json_number(stats.get("wall_time_s")),
           "build_time_s": _json_number(stats.get("build_time_s")),
           "n_variables": int(stats["n_variables"]), "n_equality": int(stats["n_equality"]),
           "n_inequality": int(stats["n_inequality"]), "jac_nnz": int(stats["jac_nnz"]),
           "message": str(solution.message), "verification": None,
           "diagnostics": diagnostics_entry(solution)}
    if solution.formulation_options:
        row["formulation_options"] = dict(solution.formulation_options)
    example = _example(name)
    row.update(dict.fromkeys(EXTRA_ROW_KEYS.get(name, ())))
    if verify:
        try:
            if example is not None:
                row.update(example.verification_report(solution))
            else:
                row["verification"] = verification_entry(solution, PEAK_KEYS.get(name, "peak"))
        except Exception as err:    # noqa: BLE001 - a failed re-simulation is reported, not raised
            row["message"] += f"; verification failed: {type(err).__name__}: {err}"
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
    return [{"group": str(group), "time_s": _json_number(time_s), "violation": _json_number(amount)}
            for group, amount, time_s in solution.worst_violations(count)]


def _error_row(problem_name, formulation, backend, solver, nodes, err: BaseException) -> dict:
    where = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
    location = f" ({Path(where.filename).name}:{where.lineno})" if where else ""
    return {"problem": problem_name, "formulation": formulation, "backend": backend, "solver": solver,
            "nodes": nodes, "status": "error", "success": False, "cost": None, "design": {},
            "iterations": None, "wall_time_s": None, "build_time_s": None, "n_variables": None,
            "n_equality": None, "n_inequality": None, "jac_nnz": None,
            "message": f"{type(err).__name__}: {err}{location}", "verification": None, "diagnostics": [],
            **dict.fromkeys(EXTRA_ROW_KEYS.get(problem_name, ()))}


def solve_row(problem, formulation: str, backend: str = "casadi", nodes: int | None = None,
              solver: str | None = None, options: Mapping | None = None, formulation_options: Mapping | None = None,
              verify: bool = True, initial_guess=None):
    """Solve one (formulation, backend) pair; returns ``(row, solution)``.

    ValueError and TypeError (bad input) propagate; any other failure of the solve becomes a row with
    status ``"error"`` and a message naming the exception (solution None). For the arm and the gait
    (:data:`EXAMPLE_MODULES`) ``initial_guess`` defaults to the example's guess and
    ``formulation_options`` are merged over the example's defaults.
    """
    from .api import solve
    from .formulations import formulation_entry
    problem, name = _resolve_problem(problem)
    nodes = check_nodes(default_nodes(name) if nodes is None else nodes)
    check_choice("formulation", formulation, FORMULATIONS)
    solver = default_solver(formulation, backend) if solver is None else solver
    check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    example = _example(name)
    base_options = getattr(example, "SOLVER_OPTIONS", SOLVER_OPTIONS)
    opts = {**base_options.get(solver, {}), **dict(options or {})}
    extra = {}
    if example is not None:
        formulation_options = {**example.FORMULATION_OPTIONS.get(formulation, {}), **dict(formulation_options or {})}
        if formulation_entry(formulation).trajectory_guess:
            extra["initial_guess"] = example.initial_guess(problem) if initial_guess is None else initial_guess
    elif initial_guess is not None:
        extra["initial_guess"] = initial_guess
    try:
        solution = solve(problem, formulation, nodes=nodes, backend=backend, solver=solver,
                         formulation_options=dict(formulation_options or {}) or None, **extra, **opts)
    except (ValueError, TypeError) as err:
        if isinstance(err, np.linalg.LinAlgError):
            return _error_row(name, formulation, backend, solver, nodes, err), None
        raise
    except Exception as err:        # noqa: BLE001 - one failed solve must not lose the whole table
        return _error_row(name, formulation, backend, solver, nodes, err), None
    return row_from_solution(solution, name, verify=verify), solution


def compare(problem="suspension", nodes: int | None = None, formulations: Iterable[str] | str | None = None,
            backends: Iterable[str] | str = BACKENDS, progress: Callable[[str], None] | None = None,
            solvers: Mapping[str, str] | None = None, options: Mapping[str, Mapping] | None = None,
            solutions: list | None = None) -> list[dict]:
    """Solve ``problem`` with every formulation on every backend; one row per solve.

    Parameters
    ----------
    problem : str or Problem
        A registered name (``"suspension"``) or a Problem.
    nodes : int, optional
        Grid points N + 1 (default: the problem's default grid, :func:`default_nodes`).
    formulations, backends : sequence of str or comma-separated str
        Default: all seven formulations (six for the arm and the gait, which have no design variables:
        :func:`default_formulations`) on both backends (SciPy's trust-constr is slow on the
        suspension: minutes per formulation already at 101 nodes).
    progress : callable(str), optional
        Called with a one-line message before and after every solve.
    solvers : mapping backend -> solver, optional
        Instead of :func:`default_solver` (e.g. ``{"scipy": "slsqp"}``).
    options : mapping solver -> options, optional
        Extra solver options, merged over :data:`SOLVER_OPTIONS` (e.g. ``{"ipopt": {"ipopt.max_iter": 200}}``).
    solutions : list, optional
        If given, the Solution of every row (None for failed ones) is appended to it.

    Returns
    -------
    list of dict
        Rows in the order formulation-major, backend-minor (see the module docstring for the keys).
    """
    problem, name = _resolve_problem(problem)
    nodes = check_nodes(default_nodes(name) if nodes is None else nodes)
    formulations = parse_names("formulations", default_formulations(problem) if formulations is None
                               else formulations, FORMULATIONS)
    backends = parse_names("backends", backends, BACKENDS)
    solvers = dict(solvers or {})
    for backend, solver in solvers.items():
        check_choice("backend", backend, BACKENDS)
        check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable taking one string; got {type(progress).__name__}")
    say = progress or (lambda message: None)
    rows, total, count = [], len(formulations) * len(backends), 0
    for formulation in formulations:
        for backend in backends:
            count += 1
            solver = solvers.get(backend) or default_solver(formulation, backend)
            say(f"[{count}/{total}] {name}: {formulation} on {backend} ({solver}), {nodes} nodes ...")
            start = time.perf_counter()
            row, solution = solve_row(problem, formulation, backend, nodes, solver,
                                      (options or {}).get(solver))
            rows.append(row)
            if solutions is not None:
                solutions.append(solution)
            say(f"[{count}/{total}] {formulation} on {backend}: {row['status']}"
                + (f", cost {row['cost']:.6g}" if row["cost"] is not None else "")
                + f" ({time.perf_counter() - start:.1f} s with set-up and re-simulation)")
    return rows


# -- output ---------------------------------------------------------------------------------------
def _fmt(value, spec: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def worst_violation(row: Mapping, limits: Mapping | None = None) -> tuple[str, float, float | None] | None:
    """The row's most violated group in the re-simulation: (name, amount SI, amount / limit or None).

    With ``limits`` (group -> limit, SI) groups are ranked by the fraction of their limit."""
    check = row.get("verification") or {}
    violations = {k: v for k, v in (check.get("max_violation") or {}).items() if v}
    if not violations:
        return None

    def fraction(name):
        limit = (limits or {}).get(name)
        return violations[name] / limit if limit else None

    key = (lambda k: fraction(k) if fraction(k) is not None else -1.0) if limits else violations.get
    name = max(violations, key=key)
    return name, violations[name], fraction(name)


def format_table(rows: Sequence[Mapping], limits: Mapping | None = None) -> str:
    """Rows as two aligned tables: the optima (cost, design, re-simulation) and the solver effort.

    ``limits`` (group -> limit in SI, e.g. :func:`dynopt_lite.examples.suspension.group_limits`)
    adds the worst re-simulated violation in per cent of its limit."""
    rows = list(rows)
    design_names = []
    for row in rows:
        for key in row.get("design") or {}:
            if key not in design_names:
                design_names.append(key)
    peak_key = next((k for row in rows for k in (row.get("verification") or {}) if k != "max_violation"),
                    "peak")
    is_peak = peak_key == "peak" or peak_key in PEAK_KEYS.values()
    optimum = [["formulation", "backend", "solver", "nodes", "status", "cost"] + design_names
               + ["re-sim peak" if is_peak else f"re-sim {peak_key}", "worst re-sim violation"]]
    effort = [["formulation", "backend", "solver", "nodes", "success", "iterations", "time (s)", "variables",
               "equality", "inequality", "jac nnz"]]
    for row in rows:
        check = row.get("verification") or {}
        worst = worst_violation(row, limits)
        if worst is None:
            worst_text = "none" if check else "-"
        else:
            name, amount, fraction = worst
            worst_text = f"{name} {amount:.3g}" + (f" ({100 * fraction:.2f} %)" if fraction is not None else "")
        design = row.get("design") or {}
        optimum.append([row["formulation"], row["backend"], row["solver"], str(row["nodes"]), row["status"],
                        _fmt(row.get("cost"), ".5f")] + [_fmt(design.get(k), ".6g") for k in design_names]
                       + [_fmt(check.get(peak_key), ".5f" if is_peak else ".3g"), worst_text])
        effort.append([row["formulation"], row["backend"], row["solver"], str(row["nodes"]),
                       _fmt(row.get("success"), ""), _fmt(row.get("iterations"), "d"),
                       _fmt(row.get("wall_time_s"), ".2f"), _fmt(row.get("n_variables"), "d"),
                       _fmt(row.get("n_equality"), "d"), _fmt(row.get("n_inequality"), "d"),
                       _fmt(row.get("jac_nnz"), "d")])
    names = {row.get("problem") for row in rows}
    note = TABLE_NOTES.get(names.pop()) if len(names) == 1 else None
    return (_align(optimum, 5) + "\n\n" + _align(effort, 4) + "\n\n"
            + (note or "cost and re-sim peak in m/s^2 for the suspension; design in SI (N/m, N s/m); "
               "re-sim: the optimal design re-simulated with a tight-tolerance integrator"))


#: The footnote of :func:`format_table` for rows of one problem (default: the suspension's).
TABLE_NOTES = {
    "arm": "cost: the effort (s); re-sim: the optimal torques re-simulated in windows of about 0.1 s "
           "(verification.window_s), each started from the grid state (the arm is open-loop unstable: a "
           "replay over the whole second ends decimetres off; see verification.open_loop_* in --json); "
           "violations in m, rad/s",
    "gait": "cost in N^2 m^2 s; re-sim: the optimal torques re-simulated open loop from the solution's "
            "initial state (landing error in m; violations in SI)",
}


def format_diagnostics(row: Mapping) -> str:
    """The row's ``diagnostics`` (worst-violated constraint groups at the grid points of a failed
    solve) as an aligned text block, or "" when there are none."""
    entries = row.get("diagnostics") or []
    if not entries:
        return ""
    table = [["group", "violation (SI)", "at t (s)"]]
    table += [[e["group"], _fmt(e.get("violation"), ".3g"), _fmt(e.get("time_s"), ".4g")] for e in entries]
    lines = _align(table, 1).splitlines()
    return "\n".join([f"{row['formulation']} on {row['backend']}: worst-violated constraint groups at the grid "
                      "points"] + ["  " + line for line in lines])


def _align(table: list[list[str]], first_numeric: int) -> str:
    widths = [max(len(str(r[i])) for r in table) for i in range(len(table[0]))]

    def line(cells):
        return "  ".join(str(c).rjust(w) if i >= first_numeric else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(table[0]), rule] + [line(r) for r in table[1:]])


def flatten_row(row: Mapping) -> dict:
    """A row with nested objects flattened to dotted keys (``design.k1``,
    ``verification.max_violation.seat_travel``): one CSV record."""
    out = {}

    def walk(prefix, value):
        if isinstance(value, Mapping):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        elif isinstance(value, (list, tuple)):
            out[prefix] = json.dumps(value)
        else:
            out[prefix] = value
    for key in ("problem",) + ROW_KEYS[:7] + ROW_KEYS[8:14] + ("build_time_s", "message"):
        if key in row:
            out[key] = row[key]
    for key in ("design", "verification"):
        walk(key, row.get(key) or {})
    for key in ("final_grip_position", "diagnostics"):
        if row.get(key):
            walk(key, row[key])
    return out


def write_csv(rows: Sequence[Mapping], path) -> Path:
    """Write rows as CSV (one record per row, nested fields as dotted columns)."""
    path = Path(path)
    records = [flatten_row(row) for row in rows]
    columns = []
    for record in records:
        for key in record:
            if key not in columns:
                columns.append(key)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        for record in records:
            writer.writerow({k: ("" if v is None else v) for k, v in record.items()})
    return path


def write_json(rows, path) -> Path:
    """Write rows (a list, or one row) as JSON by :func:`dynopt_lite.io.save_table` (bit for bit;
    readable back with :func:`dynopt_lite.io.load_table`)."""
    from .io import save_table
    return save_table(rows, path)


def reference_row(rows: Sequence[Mapping]) -> Mapping | None:
    """The successful row with the lowest re-simulated peak (the design the figures show), or None."""
    good = [r for r in rows if r.get("success") and r.get("design")]
    if not good:
        return None

    def peak(row):
        check = row.get("verification") or {}
        value = next((v for k, v in check.items() if k != "max_violation"), None)
        return value if value is not None else math.inf
    return min(good, key=peak)


def write_report(rows: Sequence[Mapping], directory, problem=None, sparsity_nodes: int = 11,
                 limits: Mapping | None = None, solutions: Sequence | None = None) -> list[Path]:
    """Write ``table.csv``, ``table.json``, ``table.txt``, the solutions and the figures to ``directory``.

    ``solutions`` (optional, e.g. the list filled by :func:`compare`) are stored one file each,
    ``solution_<formulation>_<backend>.npz`` by :func:`dynopt_lite.io.save_solution`, and load back
    bit for bit with :func:`dynopt_lite.io.load_solution`.

    Figures (PNG, matplotlib; call ``matplotlib.use("Agg")`` first where there is no display):
    ``responses.png`` (the starting design and the optimum of :func:`reference_row`, re-simulated;
    only for problems with design variables)
    and ``sparsity_<formulation>.png`` for every formulation in the rows (pattern at
    ``sparsity_nodes`` grid points, so the structure stays visible; the table has the counts at the
    solve's grid).
    """
    from . import plotting

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    written = [write_csv(rows, directory / "table.csv"), write_json(rows, directory / "table.json")]
    text = directory / "table.txt"
    text.write_text(format_table(rows, limits) + "\n")
    written.append(text)
    if solutions:
        from .io import save_solution
        for solution in (s for s in solutions if s is not None):
            written.append(save_solution(solution, directory / f"solution_{solution.formulation}_{solution.backend}.npz"))
    if problem is None:
        name = next((r.get("problem") for r in rows if r.get("problem")), None)
        if name not in PROBLEMS:
            return written
        problem = get_problem(name)
    elif isinstance(problem, str):
        problem = get_problem(problem)
    import matplotlib.pyplot as plt

    best = reference_row(rows)
    designs = {"starting design": problem.design_start()}
    if best is not None:
        designs[f"optimum ({best['formulation']}, {best['backend']}, {best['nodes']} nodes)"] = \
            [best["design"][k] for k in problem.design_names]
    if problem.design_names:        # the arm and the gait have no design to re-simulate
        fig = plotting.plot_responses(problem, designs)
        written.append(_save(fig, directory / "responses.png"))
        plt.close(fig)
    for formulation in dict.fromkeys(r["formulation"] for r in rows):
        nodes = min(sparsity_nodes, max(r["nodes"] for r in rows if r["formulation"] == formulation))
        pattern, blocks = jacobian_structure(problem, formulation, nodes)
        fig = plotting.plot_sparsity(pattern, blocks, title=f"{formulation}: constraint Jacobian at {nodes} "
                                     f"grid points ({pattern.nnz} nonzeros)")
        written.append(_save(fig, directory / f"sparsity_{formulation}.png"))
        plt.close(fig)
    return written


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path
