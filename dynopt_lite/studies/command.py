"""The ``dynopt-lite sweep`` command: a parameter study from the command line.

    dynopt-lite sweep PROBLEM --param NAME=START:STOP:COUNT [--param ...] [--starts K]
                      [--formulations F1,F2] [--nodes N] [--continuation NAME] [--out DIR]
                      [--scheduler ADDRESS] [--workers N] [--max-iter K] [--json] [--quiet]

A progress line per finished point on stderr (points done, failed, running; elapsed and estimated
time), then the summary table (:func:`dynopt_lite.studies.sweep.format_sweep_table`) on stdout, or
with ``--json`` one JSON list of rows. ``--out DIR`` keeps every finished point in DIR; the same
command run again resumes, naming the reused points on stderr. Exit status as ``compare``'s: 0 when
every point succeeds and verifies, 1 when a point fails, 2 for a usage error (Dask absent included),
3 when a point is not verified by its re-simulation.
"""

from __future__ import annotations

import json
import sys

__all__ = ["add_parser", "run"]


def add_parser(commands) -> None:
    """Add the ``sweep`` subcommand to the command line's subparsers."""
    sweep = commands.add_parser("sweep", help="a parameter study over a grid, on Dask (the sweep extra)")
    sweep.add_argument("problem", help="example problem (see dynopt-lite list)")
    sweep.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=START:STOP:COUNT",
        help="a builder keyword of the problem and its values (COUNT evenly spaced, ends included; or "
        "NAME=VALUE), SI units; repeat for a grid",
    )
    sweep.add_argument("--starts", default="1", help="starts per grid point: the default and K - 1 seeded random ones")
    sweep.add_argument("--seed", default="0", help="seed of the random starts (default 0)")
    sweep.add_argument(
        "--formulations", default=None, help="comma-separated formulations (default: every one that applies)"
    )
    sweep.add_argument("--nodes", "-n", default=None, help="grid points N + 1 (default: the problem's default grid)")
    sweep.add_argument("--continuation", default=None, metavar="NAME", help="solve along NAME by continuation")
    sweep.add_argument("--out", default=None, metavar="DIR", help="keep every finished point in DIR; rerun to resume")
    sweep.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler, tcp://HOST:PORT"
    )
    sweep.add_argument("--workers", default=None, help="worker processes of the local cluster (default: one per core)")
    sweep.add_argument("--max-iter", default=None, help="iteration limit of the solver")
    sweep.add_argument("--json", action="store_true", help="print one JSON list of rows on stdout")
    sweep.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")


def _integer(flag: str, text, minimum: int) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{flag} must be an integer >= {minimum}; got {text!r}") from None
    if value < minimum:
        raise ValueError(f"{flag} must be an integer >= {minimum}; got {value}")
    return value


def run(args) -> int:
    """Run ``dynopt-lite sweep`` with parsed ``args``; returns the exit status (ValueError for a
    usage error, which the command line prints as one line with status 2)."""
    from .cluster import require_dask

    try:
        require_dask()
    except ImportError as err:
        print(f"dynopt-lite: error: {err}", file=sys.stderr)
        return 2
    from ..examples import get_example
    from .grid import parse_range
    from .sweep import sweep

    example = get_example(args.problem)
    if not args.param:
        raise ValueError("sweep: give at least one --param NAME=START:STOP:COUNT")
    grid = {}
    for text in args.param:
        name, values = parse_range(text)
        if name in grid:
            raise ValueError(f"--param {name} is given more than once; give each parameter once")
        grid[name] = values
    starts = _integer("--starts", args.starts, 1)
    seed = _integer("--seed", args.seed, 0)
    nodes = _integer("--nodes", args.nodes, 3)
    workers = _integer("--workers", args.workers, 1)
    max_iter = _integer("--max-iter", args.max_iter, 1)
    options = {}
    if max_iter is not None:
        from ..cli import ITERATION_OPTIONS

        options = {ITERATION_OPTIONS["ipopt"]: max_iter}
    say = (lambda message: None) if args.quiet else (lambda message: print(message, file=sys.stderr, flush=True))

    def progress(event):
        if event.reused:
            return
        say(event.line())

    result = sweep(
        example.name,
        grid,
        formulations=args.formulations,
        nodes=nodes,
        options=options,
        starts=starts,
        seed=seed,
        continuation=args.continuation,
        out=args.out,
        scheduler=args.scheduler,
        workers=workers,
        progress=progress,
    )
    if result.reused:
        names = [f"{result.points[i].label} ({path.name})" for i, path in zip(result.reused_points, result.reused)]
        print(
            f"dynopt-lite: reused {len(names)} finished point(s) from {args.out} (delete them to solve again): "
            + "; ".join(names),
            file=sys.stderr,
        )
    if args.json:
        sys.stdout.write(json.dumps(result.rows, indent=1, allow_nan=False) + "\n")
    else:
        print(result.table())
        for row in result.rows:
            if not row["success"]:
                print(f"point {row['point']}: {row['status']}: {row['message']}")
    if not all(row["success"] for row in result.rows):
        return 1
    return 3 if any(row.get("verified") is False for row in result.rows) else 0
