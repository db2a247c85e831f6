"""The command line: ``dynopt-lite`` (also ``python -m dynopt_lite``).

    dynopt-lite solve suspension --formulation F --backend B [--solver S] [--nodes N] [--json] [--out DIR]
    dynopt-lite compare suspension [--nodes N] [--formulations F1,F2,...] [--backends B1,B2]
                                   [--json] [--out DIR]
    dynopt-lite list

Progress goes to stderr; stdout gets the aligned table, or with ``--json`` exactly one JSON document
(a row object for ``solve``, a list of rows for ``compare``; keys in :mod:`dynopt_lite.compare`).
``--out DIR`` also writes the table (CSV, JSON, text) and the figures (responses of the starting and
optimal designs, one labelled sparsity pattern per formulation). ``--nodes`` is the number of grid
points N + 1.

Exit status: 0 when every solve succeeds, 1 when a solve fails, 2 for a usage error (one line on
stderr, no traceback).
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .formulations import FORMULATIONS
from .solvers import SOLVERS

PROG = "dynopt-lite"
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """A mistake in the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):          # one line, no usage dump
        raise UsageError(message)


def _build_parser() -> argparse.ArgumentParser:
    from .compare import PROBLEMS
    parser = _Parser(prog=PROG, description="Optimization-based formulations for dynamic response "
                     "optimization (Wang & Arora): solve and compare benchmark problems.")
    commands = parser.add_subparsers(dest="command", metavar="{solve,compare,list}", parser_class=_Parser)
    commands.required = True
    problems = ", ".join(PROBLEMS)

    solve = commands.add_parser("solve", help="solve a benchmark with one formulation on one backend")
    solve.add_argument("problem", help=f"benchmark problem ({problems})")
    solve.add_argument("--formulation", "-f", required=True, help=f"one of {', '.join(FORMULATIONS)}")
    solve.add_argument("--backend", "-b", default="casadi", help=f"one of {', '.join(SOLVERS)} (default casadi)")
    solve.add_argument("--solver", "-s", default=None,
                       help="casadi: ipopt (default) or sqpmethod; scipy: trust-constr (default; slsqp "
                            "for the conventional formulation) or slsqp")

    compare = commands.add_parser("compare", help="solve a benchmark with many formulations and backends")
    compare.add_argument("problem", help=f"benchmark problem ({problems})")
    compare.add_argument("--formulations", default=",".join(FORMULATIONS),
                         help="comma-separated formulations (default: all seven)")
    compare.add_argument("--backends", default="casadi",
                         help=f"comma-separated backends from {', '.join(SOLVERS)} (default: casadi; "
                              "SciPy's trust-constr takes minutes per formulation on the suspension)")
    for sub in (solve, compare):
        sub.add_argument("--nodes", "-n", default=None, help="number of grid points N + 1 "
                         "(default: the problem's default grid)")
        sub.add_argument("--json", action="store_true", help="print one JSON document on stdout")
        sub.add_argument("--out", default=None, metavar="DIR",
                         help="also write table.csv, table.json, table.txt and the figures to DIR")
        sub.add_argument("--max-iter", default=None, help="iteration limit of the solver")
        sub.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")

    commands.add_parser("list", help="list problems, formulations, backends and solvers")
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


def _iteration_options(solver_names, max_iter):
    if max_iter is None:
        return {}
    keys = {"ipopt": "ipopt.max_iter", "sqpmethod": "max_iter", "trust-constr": "maxiter", "slsqp": "maxiter"}
    return {solver: {keys[solver]: max_iter} for solver in solver_names}


def _emit_json(document) -> None:
    sys.stdout.write(json.dumps(document, indent=1, allow_nan=False) + "\n")


def _run(args) -> int:
    from . import compare as harness

    if args.command == "list":
        print("problems:     " + ", ".join(harness.PROBLEMS))
        print("formulations: " + ", ".join(FORMULATIONS))
        for backend, solvers in SOLVERS.items():
            print(f"backend {backend}: solvers " + ", ".join(solvers))
        return EXIT_OK
    from .validation import check_choice, check_nodes
    check_choice("problem", args.problem, harness.PROBLEMS)
    nodes = _positive_int("--nodes", args.nodes)
    max_iter = _positive_int("--max-iter", args.max_iter)
    problem = harness.get_problem(args.problem)
    progress = (lambda message: None) if args.quiet else (lambda message: print(message, file=sys.stderr,
                                                                                flush=True))
    limits = _limits(args.problem, problem)
    if args.command == "solve":
        check_choice("formulation", args.formulation, FORMULATIONS)
        check_choice("backend", args.backend, SOLVERS)
        solver = args.solver or harness.default_solver(args.formulation, args.backend)
        check_choice(f"solver for backend {args.backend!r}", solver, SOLVERS[args.backend])
        grid = check_nodes(nodes if nodes is not None else harness.default_nodes(args.problem))
        progress(f"{args.problem}: {args.formulation} on {args.backend} ({solver}), {grid} nodes ...")
        row, _ = harness.solve_row(problem, args.formulation, args.backend, grid, solver,
                                   _iteration_options([solver], max_iter).get(solver))
        progress(f"{args.formulation} on {args.backend}: {row['status']}"
                 + (f" ({row['wall_time_s']:.2f} s)" if row["wall_time_s"] is not None else ""))
        rows, document = [row], row
    else:
        backends = harness.parse_names("backends", args.backends, tuple(SOLVERS))
        formulations = harness.parse_names("formulations", args.formulations, FORMULATIONS)
        solver_names = {harness.default_solver(f, b) for f in formulations for b in backends}
        rows = harness.compare(problem, nodes=nodes, formulations=formulations, backends=backends,
                               progress=progress, options=_iteration_options(solver_names, max_iter))
        document = rows
    if args.out:
        progress(f"writing tables and figures to {args.out} ...")
        import matplotlib
        matplotlib.use("Agg")
        try:
            written = harness.write_report(rows, args.out, problem, limits=limits)
        except OSError as err:
            raise UsageError(f"cannot write to {args.out}: {err.strerror or err}") from None
        progress("wrote " + ", ".join(p.name for p in written))
    if args.json:
        _emit_json(document)
    else:
        print(harness.format_table(rows, limits))
        for row in rows:
            if not row["success"]:
                print(f"{row['formulation']} on {row['backend']}: {row['status']}: {row['message']}")
    return EXIT_OK if all(row["success"] for row in rows) else EXIT_FAILED


def _limits(name: str, problem):
    if name == "suspension":
        from .examples.suspension import group_limits
        return group_limits(problem)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    import numpy as np

    parser = _build_parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
        return _run(args)
    except SystemExit as exc:           # --help, --version: argparse has printed what was asked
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
        return 130


if __name__ == "__main__":      # pragma: no cover
    sys.exit(main())
