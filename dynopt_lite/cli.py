"""The command line: ``dynopt-lite`` (also ``python -m dynopt_lite``).

    dynopt-lite solve PROBLEM --formulation F [--backend B] [--solver S] [--nodes N] [PROBLEM OPTIONS]
                              [--max-iter K] [--mesh-tolerance TOL] [--json] [--out DIR] [--quiet]
    dynopt-lite compare PROBLEM [--nodes N] [--formulations F1,F2,...] [--backends B1,B2] [PROBLEM OPTIONS]
                                [--max-iter K] [--mesh-tolerance TOL] [--json] [--out DIR] [--quiet]
    dynopt-lite sweep PROBLEM --param NAME=START:STOP:COUNT [--param ...] [--starts K] [--continuation NAME]
                              [--out DIR] [--scheduler ADDRESS] [--workers N] [--json]  (dynopt_lite.studies.command)
    dynopt-lite list

The problems are the registered examples (:mod:`dynopt_lite.examples.registry`; ``dynopt-lite list``
shows them with their default grids): ``suspension``, ``arm``, ``gait`` and ``isolator``. Their
problem options come from the examples' records, each a number in SI units within a stated range and
a usage error on another problem: ``--load KG`` (arm: the carried mass) and ``--speed V`` (gait: the
walking speed). The backend defaults to casadi (IPOPT); solver names are those of
:data:`dynopt_lite.solvers.SOLVERS`. A formulation that does not apply to the problem (the
conventional one on a problem without design variables) and a name repeated in ``--formulations`` or
``--backends`` are usage errors.

Progress goes to stderr (the events of :mod:`dynopt_lite.events`, one line each); stdout gets the
aligned tables, or with ``--json`` exactly one JSON document (a row object for ``solve``, a list of
rows for ``compare``; keys in :mod:`dynopt_lite.rows`).
``verification`` is the example's a-posteriori check by re-simulation; ``verified`` is the verdict of
:meth:`dynopt_lite.Solution.verify`: false when a constraint group, a boundary condition or the cost
of the re-simulation misses by more than :data:`dynopt_lite.rows.VERIFICATION_TOLERANCE` of its
scale (``verification_reason`` names it), null when not re-simulated. A failed solve prints after the table
the worst-violated constraint groups at the grid points (``diagnostics`` in the JSON row).

``--out DIR`` writes the table (CSV, JSON, text), each Solution (``solution_<formulation>_<backend>.npz``,
loadable with :func:`dynopt_lite.io.load_solution`) and the figures. With ``compare`` it also stores
every row in ``DIR/rows`` as soon as it finishes (atomically), so an interrupted comparison keeps its
finished rows, and the same command run again resumes: it reuses the rows finished for the same
problem, parameters, grid, formulation, backend, solver and options (and says so on stderr) and solves
the rest.

``--mesh-tolerance TOL`` refines each solve's grid from ``--nodes`` until every interval's relative
error estimate is at most TOL (:mod:`dynopt_lite.refine`); the row's ``mesh_refinement`` holds the
rounds (nodes, largest estimate, cost, iterations, time) and the status (a limit reached is a status,
not a failure), and ``nodes`` is the final grid's.

Exit status: 0 when every solve succeeds and no row is unverified, 1 when a solve fails, 2 for a
usage error (one line on stderr, no traceback), 3 when every solve succeeds but a row is not verified
by its re-simulation, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from .formulations import FORMULATIONS, applicable_formulations, default_solver
from .solvers import SOLVERS

PROG = "dynopt-lite"
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_UNVERIFIED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: The iteration-limit option of each solver, for ``--max-iter``.
ITERATION_OPTIONS = {
    "ipopt": "ipopt.max_iter",
    "sqpmethod": "max_iter",
    "sqp": "max_iter",
    "trust-constr": "maxiter",
    "slsqp": "maxiter",
}


class UsageError(Exception):
    """A mistake in the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise UsageError(message)


def _problem_flags() -> dict:
    """Flag -> [(example, Parameter)] over the registered examples, in registration order."""
    from .examples import EXAMPLES

    flags = {}
    for example in EXAMPLES.values():
        for parameter in example.parameters:
            flags.setdefault(parameter.flag, []).append((example, parameter))
    return flags


def _solver_help() -> str:
    return (
        "; ".join(f"{backend}: {', '.join(names)}" for backend, names in SOLVERS.items())
        + " (default: the formulation's default on the backend, e.g. ipopt on casadi)"
    )


def _build_parser() -> argparse.ArgumentParser:
    from .examples import EXAMPLES

    parser = _Parser(
        prog=PROG,
        description="Optimization-based formulations for dynamic response "
        "optimization (Wang & Arora): solve and compare the worked examples.",
    )
    commands = parser.add_subparsers(dest="command", metavar="{solve,compare,sweep,list}", parser_class=_Parser)
    commands.required = True
    problems = ", ".join(EXAMPLES)

    solve = commands.add_parser("solve", help="solve an example with one formulation on one backend")
    solve.add_argument("problem", help=f"example problem ({problems})")
    solve.add_argument("--formulation", "-f", required=True, help=f"one of {', '.join(FORMULATIONS)}")
    solve.add_argument("--backend", "-b", default="casadi", help=f"one of {', '.join(SOLVERS)} (default casadi)")
    solve.add_argument("--solver", "-s", default=None, help=_solver_help())

    compare = commands.add_parser("compare", help="solve an example with many formulations and backends")
    compare.add_argument("problem", help=f"example problem ({problems})")
    compare.add_argument(
        "--formulations", default=None, help="comma-separated formulations, each once (default: every one that applies)"
    )
    compare.add_argument(
        "--backends",
        default="casadi",
        help=f"comma-separated backends from {', '.join(SOLVERS)}, each once (default: casadi; "
        "SciPy's trust-constr takes minutes per formulation on the suspension)",
    )
    flags = _problem_flags()
    for sub in (solve, compare):
        sub.add_argument(
            "--nodes", "-n", default=None, help="number of grid points N + 1 (default: the problem's default grid)"
        )
        sub.add_argument("--json", action="store_true", help="print one JSON document on stdout")
        sub.add_argument(
            "--out",
            default=None,
            metavar="DIR",
            help="also write table.csv, table.json, table.txt, the solutions (.npz) and the figures "
            "to DIR (compare: finished rows kept in DIR/rows, reused by a rerun)",
        )
        sub.add_argument("--max-iter", default=None, help="iteration limit of the solver")
        sub.add_argument(
            "--mesh-tolerance",
            default=None,
            metavar="TOL",
            help="refine the grid until every interval's relative error estimate is at most TOL (> 0)",
        )
        sub.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
        for flag, owners in flags.items():
            unit = owners[0][1].unit
            sub.add_argument(
                flag,
                default=None,
                metavar=unit.upper(),
                help="; ".join(
                    f"{example.name} only: {p.help}, {p.allowed} (default {p.default:g})" for example, p in owners
                ),
            )

    from .studies.command import add_parser as add_sweep_parser

    add_sweep_parser(commands)
    commands.add_parser("list", help="list problems, problem options, formulations, backends and solvers")
    return parser


def _positive_int(name: str, text) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"{name} must be an integer; got {text!r}") from None
    if value < 1:
        raise UsageError(f"{name} must be a positive integer; got {value}")
    return value


def _number(name: str, text) -> float:
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{name} must be a number; got {text!r}") from None


def _problem_parameters(args, example) -> tuple[dict, dict]:
    """(every parameter of the example with defaults filled in, the ones given on the command line),
    from the problem options, each checked against its range."""
    given = {}
    for flag, owners in _problem_flags().items():
        text = getattr(args, flag[2:].replace("-", "_"), None)
        if text is None:
            continue
        parameter = next((p for owner, p in owners if owner is example), None)
        if parameter is None:
            names = ", ".join(repr(owner.name) for owner, _ in owners)
            raise UsageError(f"{flag} applies only to problem {names}, not to {args.problem!r}")
        if text in parameter.words:
            given[parameter.keyword] = text
            continue
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or not parameter.lower <= value <= parameter.upper:
            words = "".join(f" or {word!r}" for word in parameter.words)
            raise UsageError(
                f"{flag} must be a finite number from {parameter.lower:g} to {parameter.upper:g} "
                f"{parameter.unit}{words}; got {text!r}"
            )
        given[parameter.keyword] = value
    return example.parameter_values(given), given


def _iteration_options(solver_names, max_iter):
    if max_iter is None:
        return {}
    unknown = sorted(set(solver_names) - set(ITERATION_OPTIONS))
    if unknown:
        raise UsageError(
            f"--max-iter: the iteration-limit option of solver {unknown[0]!r} is not known to the "
            f"command line (known: {', '.join(ITERATION_OPTIONS)})"
        )
    return {solver: {ITERATION_OPTIONS[solver]: max_iter} for solver in solver_names}


def _emit_json(document) -> None:
    sys.stdout.write(json.dumps(document, indent=1, allow_nan=False) + "\n")


def _list() -> int:
    from .examples import EXAMPLES

    print("problems:     " + ", ".join(EXAMPLES))
    for example in EXAMPLES.values():
        options = "".join(
            f"; {p.flag} {p.unit.upper()}: {p.help} ({p.allowed}, default {p.default:g})" for p in example.parameters
        )
        print(f"  {example.name}: {example.description} (default {example.default_nodes} nodes){options}")
    print(
        "problem options: "
        + ", ".join(
            f"{flag} {owners[0][1].unit.upper()} (" + ", ".join(e.name for e, _ in owners) + ")"
            for flag, owners in _problem_flags().items()
        )
    )
    print("formulations: " + ", ".join(FORMULATIONS))
    for backend, solvers in SOLVERS.items():
        print(f"backend {backend}: solvers " + ", ".join(solvers))
    return EXIT_OK


def _sweep(args) -> int:
    """``dynopt-lite sweep``: a parameter study (:mod:`dynopt_lite.studies.command`)."""
    from .studies.command import run

    return run(args)


def _run(args) -> int:
    from . import compare as harness
    from .examples import get_example
    from .validation import check_choice, check_nodes

    if args.command == "list":
        return _list()
    if args.command == "sweep":
        return _sweep(args)
    example = get_example(args.problem)
    parameters, given = _problem_parameters(args, example)
    nodes = _positive_int("--nodes", args.nodes)
    max_iter = _positive_int("--max-iter", args.max_iter)
    mesh = {} if args.mesh_tolerance is None else {"mesh_tolerance": _number("--mesh-tolerance", args.mesh_tolerance)}
    problem = example.build(**parameters)
    applicable = applicable_formulations(problem)
    if args.command == "solve":
        check_choice("formulation", args.formulation, FORMULATIONS)
        formulations = [args.formulation]
    else:
        backends = harness.parse_names("backends", args.backends, tuple(SOLVERS))
        formulations = harness.parse_names(
            "formulations", applicable if args.formulations is None else args.formulations, FORMULATIONS
        )
    for name in formulations:
        if name not in applicable:
            raise UsageError(
                f"formulation {name!r} does not apply to problem {args.problem!r} (the conventional "
                "formulation optimizes design variables, forces or a free initial state, and it has none); "
                "choose one of " + ", ".join(applicable)
            )
    units = {p.keyword: p.unit for p in example.parameters}
    label = args.problem + "".join(
        f" ({k} = {v:g} {units[k]})" if not isinstance(v, str) else f" ({k} {v})" for k, v in given.items()
    )
    say = (lambda event: None) if args.quiet else (lambda event: print(event, file=sys.stderr, flush=True))
    limits = example.group_limits(problem) if example.group_limits is not None else None
    if args.command == "solve":
        check_choice("backend", args.backend, SOLVERS)
        solver = args.solver or default_solver(args.formulation, args.backend)
        check_choice(f"solver for backend {args.backend!r}", solver, SOLVERS[args.backend])
        grid = check_nodes(nodes if nodes is not None else example.default_nodes)
        say(f"{label}: {args.formulation} on {args.backend} ({solver}), {grid} nodes ...")
        row, solution = harness.solve_row(
            problem,
            args.formulation,
            args.backend,
            grid,
            solver,
            {**(_iteration_options([solver], max_iter).get(solver) or {}), **mesh},
            parameters=parameters,
        )
        say(
            f"{args.formulation} on {args.backend}: {row.status}"
            + (f" ({row.wall_time_s:.2f} s)" if row.wall_time_s is not None else "")
        )
        rows, solutions, document = [row], [solution], row.to_json()
    else:
        solver_names = {default_solver(f, b) for f in formulations for b in backends}
        checkpoint = Path(args.out) / "rows" if args.out else None
        try:
            result = harness.compare(
                problem,
                nodes=nodes,
                formulations=formulations,
                backends=backends,
                progress=say,
                options={
                    name: {**_iteration_options(solver_names, max_iter).get(name, {}), **mesh} for name in solver_names
                },
                parameters=parameters,
                checkpoint=checkpoint,
            )
        except KeyboardInterrupt:
            if checkpoint is not None:
                kept = len(list(checkpoint.glob("row_*.json"))) if checkpoint.is_dir() else 0
                print(
                    f"{PROG}: interrupted; {kept} finished row(s) kept in {checkpoint}: run the same command "
                    "again to resume",
                    file=sys.stderr,
                )
            raise
        if result.reused:
            print(
                f"{PROG}: reused {len(result.reused)} finished row(s) from {checkpoint} (delete them to solve "
                "again): " + ", ".join(path.name for path in result.reused),
                file=sys.stderr,
            )
        rows, solutions, document = list(result.rows), list(result.solutions), result.to_json()
    if args.out:
        say(f"writing tables and figures to {args.out} ...")
        import matplotlib

        matplotlib.use("Agg")
        try:
            patterns = harness.sparsity_patterns(problem, rows)
            written = harness.write_report(rows, args.out, patterns, limits=limits, solutions=solutions)
        except OSError as err:
            raise UsageError(f"cannot write to {args.out}: {err.strerror or err}") from None
        say("wrote " + ", ".join(p.name for p in written))
    if args.json:
        _emit_json(document)
    else:
        print(harness.format_table(rows, limits))
        for row in rows:
            if not row.success:
                print(f"{row.formulation} on {row.backend}: {row.status}: {row.message}")
                diagnostics = harness.format_diagnostics(row)
                if diagnostics:
                    print(diagnostics)
    if not all(row.success for row in rows):
        return EXIT_FAILED
    return EXIT_UNVERIFIED if any(row.verified is False for row in rows) else EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    import numpy as np

    parser = _build_parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
        return _run(args)
    except SystemExit as exc:  # --help, --version: argparse has printed what was asked
        return int(exc.code or 0) if isinstance(exc.code, (int, type(None))) else EXIT_USAGE
    except UsageError as err:
        print(f"{PROG}: error: {err} (see {PROG} --help)", file=sys.stderr)
        return EXIT_USAGE
    except (ValueError, TypeError, FileNotFoundError, KeyError) as err:
        if isinstance(err, np.linalg.LinAlgError):
            raise
        message = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
