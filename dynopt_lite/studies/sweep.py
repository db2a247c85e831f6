"""Parameter studies: :func:`sweep` solves a grid of problem parameters and solve settings on Dask.

    result = sweep("isolator", {"displacement_limit": [0.3, 0.4, 0.5, 0.6]}, formulations=["hs"])
    result.rows          # one row per point: the harness's row, the parameters, the study's keys
    result.front("displacement_limit")   # cost, multiplier slope and central difference along it

Two ways of running the points (:mod:`dynopt_lite.studies.task` solves one):

* independent (default): every point from its own start; with ``starts=K`` each grid point is solved
  from the default start and K - 1 perturbed ones (:mod:`dynopt_lite.studies.starts`), for
  multi-start;
* continuation (``continuation=NAME``): the points that differ only in NAME form a chain, solved in
  the order NAME's values are given, each warm-started from its predecessor's solution (falling back
  to a cold start when the warm solve fails, and skipping over a failed predecessor to the last
  success); the chains (one per formulation, grid, start and value of the other parameters) run in
  parallel.

The points run on a ``dask.distributed`` client (:mod:`dynopt_lite.studies.cluster`): a LocalCluster
by default, or ``client=`` / ``scheduler=``. A task lost with a dead worker is rescheduled by Dask;
a task that raises is retried ``retries`` times, and a task lost beyond Dask's retries (a worker that
keeps dying on it) is a failed row naming the exception, like a point whose solve raises. With
``out=DIR`` each finished point is stored atomically as it arrives (the comparison harness's
:class:`dynopt_lite.checkpoint.Checkpoint`: its row and its Solution, under a hash of what the point
depends on), and a rerun with the same arguments takes the stored points instead of solving them
again (``result.reused``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import compare
from ..checkpoint import Checkpoint
from ..examples import get_example
from ..formulations import FORMULATIONS, applicable_formulations, default_solver
from ..rows import Row
from ..solvers import SOLVERS
from ..validation import check_choice, check_int, check_nodes
from .cluster import open_client, require_dask
from .grid import Point, check_parameters, expand_grid
from .starts import start_specs
from .task import chain_carry, point_problem, solution_from_bytes, solve_point, study_row

__all__ = ["sweep", "SweepResult", "Progress", "format_sweep_table", "admissible"]


@dataclass(frozen=True)
class Progress:
    """The state of a running study, given to the ``progress`` callable after every finished point.

    ``estimated_s`` is the time still to go at the mean pace so far (None before the first solved
    point); ``row`` is the finished point's row (None for the first event, before any point ends)."""

    done: int
    failed: int
    running: int
    total: int
    elapsed_s: float
    estimated_s: float | None
    point: Point | None = None
    row: dict | None = None
    reused: bool = False

    def line(self) -> str:
        """One line for a terminal, e.g. ``[3/8] failed 0, running 2, 12 s elapsed, about 20 s to go``."""
        estimate = "" if self.estimated_s is None else f", about {self.estimated_s:.0f} s to go"
        what = ""
        if self.point is not None and self.row is not None:
            cost = self.row.get("cost")
            what = f": {self.point.label}: {'reused, ' if self.reused else ''}{self.row['status']}"
            what += f", cost {cost:.6g}" if cost is not None else ""
        return (
            f"[{self.done}/{self.total}] failed {self.failed}, running {self.running}, "
            f"{self.elapsed_s:.0f} s elapsed{estimate}{what}"
        )


@dataclass
class SweepResult:
    """The outcome of :func:`sweep`: ``rows`` in the points' order (module docstring of
    :mod:`dynopt_lite.studies.task` for the study's keys), the ``points``, the ``solutions`` (when
    asked for; None for a point whose solve raised), the stored paths of the ``reused`` points (and their
    indices, ``reused_points``) and the study's wall time."""

    rows: list[dict]
    points: list[Point]
    solutions: list | None = None
    reused: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0
    reused_points: list[int] = field(default_factory=list)

    def front(self, parameter: str, rtol: float = 0.05, **where) -> list[dict]:
        """The optimal cost along ``parameter`` for the rows matching ``where`` (row keys or
        parameter names, e.g. ``formulation="hs"``), sorted by the parameter: ``{value, cost, slope,
        central_difference, same_active_set, relative_difference, success}`` per point.
        ``central_difference`` is (J(i+1) - J(i-1)) / (p(i+1) - p(i-1)) at interior points;
        ``same_active_set`` says whether the three points have the same active set;
        ``relative_difference`` is |slope - central difference| / |central difference|, and
        ``agrees`` says whether |slope - central difference| <= ``rtol`` |central difference| +
        1e-6 |J*| / (p(i+1) - p(i-1)) (the second term for a flat front, where both are round-off)."""
        rows = [
            row
            for row in self.rows
            if all(row.get(k, row["parameters"].get(k)) == v for k, v in where.items())
            and parameter in row["parameters"]
        ]
        rows.sort(key=lambda row: row["parameters"][parameter])
        out = []
        for i, row in enumerate(rows):
            entry = {
                "value": row["parameters"][parameter],
                "cost": row["cost"],
                "slope": (row.get("slopes") or {}).get(parameter),
                "success": row["success"],
                "active_set": row.get("active_set"),
                "central_difference": None,
                "same_active_set": None,
                "relative_difference": None,
                "agrees": None,
            }
            if 0 < i < len(rows) - 1:
                before, after = rows[i - 1], rows[i + 1]
                if all(r["success"] and r["cost"] is not None for r in (before, row, after)):
                    dp = after["parameters"][parameter] - before["parameters"][parameter]
                    if dp != 0:
                        entry["central_difference"] = (after["cost"] - before["cost"]) / dp
                    entry["same_active_set"] = (
                        before.get("active_set") == row.get("active_set") == after.get("active_set")
                    )
                    cd, slope = entry["central_difference"], entry["slope"]
                    if cd is not None and slope is not None:
                        if cd != 0:
                            entry["relative_difference"] = abs(slope - cd) / abs(cd)
                        entry["agrees"] = bool(abs(slope - cd) <= rtol * abs(cd) + 1e-6 * abs(row["cost"]) / abs(dp))
            out.append(entry)
        return out

    def optima(self, tolerance: float = 1e-4, **where) -> list[dict]:
        """The distinct optima of the successful rows matching ``where``: rows whose costs agree
        within ``tolerance`` (relative) are one optimum. Sorted by cost: ``{cost, count, starts,
        admissible}`` (``admissible``: the example's verification verdict when it gives one, e.g.
        the gait's, else the row's ``verified``)."""
        rows = [
            row
            for row in self.rows
            if row["success"]
            and row["cost"] is not None
            and all(row.get(k, row["parameters"].get(k)) == v for k, v in where.items())
        ]
        rows.sort(key=lambda row: row["cost"])
        groups: list[list[dict]] = []
        for row in rows:
            if groups and abs(row["cost"] - groups[-1][0]["cost"]) <= tolerance * max(1.0, abs(groups[-1][0]["cost"])):
                groups[-1].append(row)
            else:
                groups.append([row])
        return [
            {
                "cost": group[0]["cost"],
                "count": len(group),
                "starts": [row["start"].get("index", 0) for row in group],
                "admissible": [admissible(row) for row in group],
            }
            for group in groups
        ]

    def table(self) -> str:
        """The summary table as aligned text (:func:`format_sweep_table`)."""
        return format_sweep_table(self.rows)


def admissible(row: Mapping) -> bool | None:
    """The verdict on a row's optimum: the example's ``admissible`` entry of its verification when it
    gives one (the gait's), else the row's ``verified``."""
    verification = row.get("verification") or {}
    if isinstance(verification, Mapping) and "admissible" in verification:
        return bool(verification["admissible"])
    return row.get("verified")


def format_sweep_table(rows: Sequence[Mapping]) -> str:
    """One line per point: point, formulation, nodes, parameters, start, status, cost, iterations,
    verified, the multiplier slopes and the active set (``*`` marks a point whose active set
    differ from the previous point's along the table)."""
    names = list(rows[0]["parameters"]) if rows else []
    header = ["point", "formulation", "nodes", *names, "start", "warm", "status", "cost", "iter", "verified"]
    header += [f"dJ/d{name}" for name in names] + ["active set"]
    lines, previous = [header], None
    for row in rows:
        start = row.get("start") or {}
        active = row.get("active_set")
        changed = previous is not None and active is not None and active != previous
        previous = active if active is not None else previous
        slopes = row.get("slopes") or {}
        lines.append(
            [
                str(row.get("point")),
                str(row["formulation"]),
                str(row["nodes"]),
                *(f"{row['parameters'][name]:.6g}" for name in names),
                str(start.get("index", 0)),
                str(row.get("warm_start") or "-").split(" ")[0],
                str(row["status"]),
                "-" if row["cost"] is None else f"{row['cost']:.6g}",
                "-" if row.get("iterations") is None else str(row["iterations"]),
                {True: "yes", False: "NO", None: "-"}[row.get("verified")],
                *("-" if slopes.get(name) is None else f"{slopes[name]:.6g}" for name in names),
                ("* " if changed else "") + (", ".join(active) if active is not None else "-"),
            ]
        )
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(width) for cell, width in zip(line, widths)).rstrip() for line in lines)


def _point_key(point: Point, options, verify: bool, continuation: str | None) -> dict:
    key = compare.row_key(
        point.problem,
        point.parameters,
        point.nodes,
        point.formulation,
        point.backend,
        point.solver,
        options,
        None,
        verify,
    )
    key["study"] = {"start": point.start, "continuation": continuation}
    return key


def sweep(
    problem: str,
    parameters: Mapping[str, Iterable[float]] | None = None,
    *,
    formulations: Iterable[str] | str | None = None,
    nodes: int | Sequence[int] | None = None,
    backend: str = "casadi",
    solvers: Mapping[str, str] | None = None,
    options: Mapping | None = None,
    starts: int = 1,
    start_kind: str = "random",
    seed: int = 0,
    spread: float = 0.2,
    continuation: str | None = None,
    out=None,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    retries: int = 2,
    verify: bool = True,
    solutions: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> SweepResult:
    """Solve a registered example over a grid of parameters and solve settings (module docstring).

    Parameters
    ----------
    problem : str
        A registered example (``"suspension"``, ``"gait"``, ``"arm"``, ``"isolator"``).
    parameters : mapping name -> sequence of float
        Builder keywords of the example and their values, SI (:func:`dynopt_lite.studies.grid.check_parameters`).
    formulations : sequence or comma-separated str, optional
        Default: every formulation that applies to the problem.
    nodes : int or sequence of int, optional
        Grid points N + 1 (default: the example's default grid).
    backend : str
        ``"casadi"`` (default) or ``"scipy"``.
    solvers : mapping formulation -> solver, optional
        Default: :func:`dynopt_lite.formulations.default_solver`.
    options : mapping, optional
        Solver options merged over the example's defaults (e.g. ``{"ipopt.max_iter": 500}``).
    starts : int
        Starts per grid point: the default start and ``starts - 1`` perturbed ones of kind
        ``start_kind`` ("random" or "structured"), seeded by ``seed``, of size ``spread``
        (:mod:`dynopt_lite.studies.starts`).
    continuation : str, optional
        A parameter name: solve along it by continuation (module docstring).
    out : str or Path, optional
        Folder where every finished point is stored atomically and from which a rerun resumes.
    client, scheduler, workers
        Where the points run (:func:`dynopt_lite.studies.cluster.open_client`).
    retries : int
        Times Dask retries a point whose task raised (a point whose *solve* raises is a failed row,
        not a retry).
    verify : bool
        Re-simulate every optimum (the harness's verification and verdict).
    solutions : bool
        Keep every point's Solution in ``result.solutions``.
    progress : callable(Progress), optional
        Called once when the points are submitted and after every finished point.
    """
    require_dask()
    example = get_example(problem)
    grid = check_parameters(problem, parameters or {})
    sample = example.build(**{name: values[0] for name, values in grid.items()})
    applicable = applicable_formulations(sample)
    formulations = compare.parse_names(
        "formulations", applicable if formulations is None else formulations, FORMULATIONS
    )
    for name in formulations:
        if name not in applicable:
            raise ValueError(
                f"formulation {name!r} does not apply to problem {problem!r}; choose from {', '.join(applicable)}"
            )
    check_choice("backend", backend, SOLVERS)
    grids = (
        [example.default_nodes] if nodes is None else [nodes] if isinstance(nodes, (int, np.integer)) else list(nodes)
    )
    grids = [check_nodes(n) for n in grids]
    solvers = {f: (solvers or {}).get(f) or default_solver(f, backend) for f in formulations}
    for solver in solvers.values():
        check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    options = dict(options or {})
    retries = check_int("retries", retries, 0)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable taking a Progress; got {type(progress).__name__}")
    points = expand_grid(
        problem,
        grid,
        formulations,
        grids,
        backend,
        solvers,
        start_specs(starts, start_kind, seed, spread),
        continuation,
    )
    solver_options = {solver: options for solver in set(solvers.values())}
    store = Checkpoint(out) if out is not None else None
    keys = [_point_key(p, solver_options.get(p.solver), verify, continuation) for p in points]
    with open_client(client, scheduler, workers) as dask_client:
        return _run(dask_client, points, keys, store, solver_options, verify, retries, solutions, progress)


def _stored(store, key, point):
    """The stored ``(row, solution)`` of a point, or None (no store, not stored, or a point whose
    problem cannot be built, which its task reports as a failed row)."""
    if store is None:
        return None
    try:
        problem = point_problem(point)[0]
    except (TypeError, ValueError):
        return None
    return store.load(key, problem)


def _run(client, points, keys, store, solver_options, verify, retries, keep, progress) -> SweepResult:
    from distributed import as_completed

    start = time.perf_counter()
    rows, kept, reused, reused_points = [None] * len(points), [None] * len(points), [], []
    results = {}  # point index -> finished result dict or a future
    futures = {}
    pending = []
    for point, key in zip(points, keys):
        stored = _stored(store, key, point)
        if stored is not None:
            row, solution = stored
            row = row.to_json()
            path = store.path(key)
            npz = path.with_suffix(".npz")
            data = npz.read_bytes() if npz.is_file() else None
            carry = chain_carry(data, point.parameters) if row["success"] and data is not None else None
            results[point.index] = {"row": row, "solution": data, "carry": carry}
            rows[point.index], kept[point.index] = row, solution if keep else None
            reused.append(path)
            reused_points.append(point.index)
    by_chain: dict = {}
    for point in points:
        if point.chain is not None:
            by_chain.setdefault(point.chain, []).append(point)
    for point in points:
        if point.index in results or point.chain is not None:
            continue
        future = client.submit(
            solve_point, point.__dict__, solver_options.get(point.solver), verify, None, retries=retries, pure=False
        )
        futures[future.key] = point
        pending.append(future)
    for chain in by_chain.values():
        chain.sort(key=lambda p: p.link)
        carry = None
        for point in chain:
            if point.index in results:
                done = results[point.index]
                carry = done["carry"] if done["carry"] is not None else carry
                continue
            future = client.submit(
                solve_point,
                point.__dict__,
                solver_options.get(point.solver),
                verify,
                carry,
                retries=retries,
                pure=False,
            )
            futures[future.key] = point
            pending.append(future)
            carry = future
    total, failed = len(points), sum(1 for row in rows if row is not None and not row["success"])
    done = len(reused)

    def report(point=None, row=None, was_reused=False):
        if progress is None:
            return
        elapsed = time.perf_counter() - start
        solved = done - len(reused)
        estimated = elapsed / solved * (total - done) if solved > 0 else None
        running = 0
        if done < total:
            busy = sum(len(keys) for keys in client.processing().values())
            running = min(busy, sum(client.nthreads().values()), total - done)
        progress(Progress(done, failed, running, total, elapsed, estimated, point, row, was_reused))

    report()
    try:
        for future in as_completed(pending):
            point = futures[future.key]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 - a task lost beyond Dask's retries is a failed row
                result = {"row": study_row(point, error=err, verify=verify, warm_start=None), "solution": None}
            row = result["row"]
            solution = None
            if result["solution"] is not None:
                solution = solution_from_bytes(result["solution"], point_problem(point)[0])
            if store is not None:
                store.save(keys[point.index], Row.from_json(row), solution)
            rows[point.index] = row
            kept[point.index] = solution if keep else None
            done += 1
            failed += not row["success"]
            report(point, row)
    except BaseException:
        client.cancel(pending)
        raise
    return SweepResult(
        rows=rows,
        points=points,
        solutions=kept if keep else None,
        reused=reused,
        reused_points=reused_points,
        wall_time_s=time.perf_counter() - start,
    )
