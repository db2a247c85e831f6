"""The command line: ``dynopt-lite`` (also ``python -m dynopt_lite``).

    dynopt-lite solve suspension --formulation F --backend B [--solver S] [--nodes N] [--json] [--out DIR]
    dynopt-lite solve arm --formulation F [--nodes N] [--load KG] [--json]
    dynopt-lite solve gait --formulation F [--nodes N] [--speed V] [--json]
    dynopt-lite compare PROBLEM [--nodes N] [--formulations F1,F2,...] [--backends B1,B2]
                                [--load KG | --speed V] [--json] [--out DIR]
    dynopt-lite list

Problems (:data:`dynopt_lite.compare.PROBLEMS`): ``suspension`` (the vehicle of the report's Section 8;
default grid 401 nodes), ``arm`` (the 9-DOF lifting task, :mod:`dynopt_lite.examples.arm`; default 21
nodes; ``--load`` the carried mass in kg, default 2) and ``gait`` (the periodic step of the five-link
walker, :mod:`dynopt_lite.examples.gait`; default 81 nodes; ``--speed`` in m/s, default 1.2, with the
step length 0.6 m). ``--load`` and ``--speed`` must be finite and > 0 and are usage errors on another
problem. The backend defaults to casadi (IPOPT). The arm and the gait start from their examples'
initial guesses, with TR and HS using accelerations as variables; they have no design variables, so
the conventional formulation does not apply to them (a usage error).

Progress goes to stderr; stdout gets the aligned table, or with ``--json`` exactly one JSON document
(a row object for ``solve``, a list of rows for ``compare``; keys in :mod:`dynopt_lite.compare`).
``cost`` is the problem's cost: the peak seat acceleration of the suspension (m/s^2), the effort of the
arm (s), the squared torques of the gait (N^2 m^2 s). ``verification`` is the problem's a-posteriori
check by re-simulation: for the suspension the true peak and the worst violation of each constraint
group; for the arm, which is open-loop unstable along the optimum, the torques re-simulated in windows
of about 0.1 s restarted from the grid states (``final_grip_error_m``, and the row's
``final_grip_position`` in m, world frame), next to the honestly labelled open-loop replay of the whole
second (``open_loop_final_grip_position``, ``open_loop_final_grip_error_m``, decimetres off for every
formulation); for the gait the landing error, the periodicity residuals and admissibility.

A failed solve (iteration limit, infeasible, ...) prints after the table the worst-violated constraint
groups at the grid points, when in time and by how much; the JSON row has them as ``diagnostics``
(a list of ``{"group", "time_s", "violation"}``, SI; empty for a successful solve).
``--out DIR`` also writes the table (CSV, JSON, text), each Solution (``solution_<formulation>_<backend>.npz``,
loadable bit for bit with :func:`dynopt_lite.io.load_solution`) and the figures (responses of the starting and
optimal designs for the suspension, one labelled sparsity pattern per formulation). ``--nodes`` is
the number of grid points N + 1.

Exit status: 0 when every solve succeeds, 1 when a solve fails, 2 for a usage error (one line on
stderr, no traceback).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

from .formulations import FORMULATIONS, applicable_formulations
from .solvers import SOLVERS

PROG = "dynopt-lite"
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
#: Problem-specific options: flag -> (problem, builder keyword, unit). Each is a finite number > 0.
PROBLEM_FLAGS = {"--load": ("arm", "load_mass", "kg"), "--speed": ("gait", "speed", "m/s")}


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
                       help="casadi: ipopt (default), sqp (the library's sparse SQP) or sqpmethod; scipy: "
                            "trust-constr (default; slsqp for the conventional formulation) or slsqp")

    compare = commands.add_parser("compare", help="solve a benchmark with many formulations and backends")
    compare.add_argument("problem", help=f"benchmark problem ({problems})")
    compare.add_argument("--formulations", default=None,
                         help="comma-separated formulations (default: all seven; six for arm and gait, "
                              "which have no design variables for the conventional formulation)")
    compare.add_argument("--backends", default="casadi",
                         help=f"comma-separated backends from {', '.join(SOLVERS)} (default: casadi; "
                              "SciPy's trust-constr takes minutes per formulation on the suspension)")
    for sub in (solve, compare):
        sub.add_argument("--nodes", "-n", default=None, help="number of grid points N + 1 "
                         "(default: the problem's default grid)")
        sub.add_argument("--json", action="store_true", help="print one JSON document on stdout")
        sub.add_argument("--out", default=None, metavar="DIR",
                         help="also write table.csv, table.json, table.txt, the solutions (.npz) and the figures to DIR")
        sub.add_argument("--max-iter", default=None, help="iteration limit of the solver")
        sub.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
        sub.add_argument("--load", default=None, metavar="KG",
                         help="arm only: the load mass carried at the grip point, kg (default 2)")
        sub.add_argument("--speed", default=None, metavar="V",
                         help="gait only: the walking speed, m/s (default 1.2; step time 0.6 m / V)")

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


def _positive_number(name: str, text: str, unit: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{name} must be a number in {unit}; got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise UsageError(f"{name} must be a finite number > 0 (in {unit}); got {text!r}")
    return value


def _problem_overrides(args) -> dict:
    """Builder keywords from the problem-specific flags (:data:`PROBLEM_FLAGS`), checked."""
    overrides = {}
    for flag, (owner, keyword, unit) in PROBLEM_FLAGS.items():
        text = getattr(args, flag[2:], None)
        if text is None:
            continue
        if args.problem != owner:
            raise UsageError(f"{flag} applies only to problem {owner!r}, not to {args.problem!r}")
        overrides[keyword] = _positive_number(flag, text, unit)
    return overrides


def _iteration_options(solver_names, max_iter):
    if max_iter is None:
        return {}
    keys = {"ipopt": "ipopt.max_iter", "sqpmethod": "max_iter", "sqp": "max_iter", "trust-constr": "maxiter",
            "slsqp": "maxiter"}
    return {solver: {keys[solver]: max_iter} for solver in solver_names}


def _emit_json(document) -> None:
    sys.stdout.write(json.dumps(document, indent=1, allow_nan=False) + "\n")


def _run(args) -> int:
    from . import compare as harness

    if args.command == "list":
        print("problems:     " + ", ".join(harness.PROBLEMS))
        print("problem options: " + ", ".join(f"{flag} {unit.upper()} ({owner})"
                                             for flag, (owner, _, unit) in PROBLEM_FLAGS.items()))
        print("formulations: " + ", ".join(FORMULATIONS))
        for backend, solvers in SOLVERS.items():
            print(f"backend {backend}: solvers " + ", ".join(solvers))
        return EXIT_OK
    from .validation import check_choice, check_nodes
    check_choice("problem", args.problem, harness.PROBLEMS)
    overrides = _problem_overrides(args)
    nodes = _positive_int("--nodes", args.nodes)
    max_iter = _positive_int("--max-iter", args.max_iter)
    problem = harness.get_problem(args.problem, **overrides)
    asked = [args.formulation] if args.command == "solve" else (args.formulations or "").split(",")
    applicable = applicable_formulations(problem)
    for name in (name.strip() for name in asked):
        if name in FORMULATIONS and name not in applicable:
            raise UsageError(f"formulation {name!r} does not apply to problem {args.problem!r} (the conventional "
                             f"formulation optimizes design variables only, and it has none); choose one of "
                             + ", ".join(applicable))
    label = args.problem + "".join(f" ({k} = {v:g} {harness.PROBLEM_PARAMETERS[args.problem][k]})"
                                   for k, v in overrides.items())
    progress = (lambda message: None) if args.quiet else (lambda message: print(message, file=sys.stderr,
                                                                                flush=True))
    limits = _limits(args.problem, problem)
    if args.command == "solve":
        check_choice("formulation", args.formulation, FORMULATIONS)
        check_choice("backend", args.backend, SOLVERS)
        solver = args.solver or harness.default_solver(args.formulation, args.backend)
        check_choice(f"solver for backend {args.backend!r}", solver, SOLVERS[args.backend])
        grid = check_nodes(nodes if nodes is not None else harness.default_nodes(args.problem))
        progress(f"{label}: {args.formulation} on {args.backend} ({solver}), {grid} nodes ...")
        row, solution = harness.solve_row(problem, args.formulation, args.backend, grid, solver,
                                          _iteration_options([solver], max_iter).get(solver))
        solutions = [solution] if solution is not None else []
        progress(f"{args.formulation} on {args.backend}: {row['status']}"
                 + (f" ({row['wall_time_s']:.2f} s)" if row["wall_time_s"] is not None else ""))
        rows, document = [row], row
    else:
        backends = harness.parse_names("backends", args.backends, tuple(SOLVERS))
        formulations = harness.parse_names("formulations", harness.default_formulations(problem)
                                           if args.formulations is None else args.formulations, FORMULATIONS)
        solver_names = {harness.default_solver(f, b) for f in formulations for b in backends}
        solutions = []
        rows = harness.compare(problem, nodes=nodes, formulations=formulations, backends=backends,
                               progress=progress, options=_iteration_options(solver_names, max_iter),
                               solutions=solutions)
        document = rows
    if args.out:
        progress(f"writing tables and figures to {args.out} ...")
        import matplotlib
        matplotlib.use("Agg")
        try:
            written = harness.write_report(rows, args.out, problem, limits=limits, solutions=solutions)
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
                diagnostics = harness.format_diagnostics(row)
                if diagnostics:
                    print(diagnostics)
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
