"""What every benchmark script shares: the stamp line, fresh subprocesses with one BLAS thread and a
budget, number and table formatting, solving through :func:`dynopt_lite.compare.solve_row`, and the
``results.json`` file of the studies that keep one.

Not a study: the scripts beside this module import it (``python benchmarks/NAME.py`` puts this folder
on ``sys.path``). Nothing here patches library code; every time comes from the library's own record
(``Solution.stats``: ``build_time_s``, ``wall_time_s``, the solver interface's ``timings`` and
``solver_stats``; ``Solution.history``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: the environment of every measurement: one BLAS/OpenMP thread, so that a measurement does not
#: depend on how many cores the other jobs on the machine leave free
ONE_BLAS_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


# ------------------------------------------------------------------------------------------------
# the stamp line
# ------------------------------------------------------------------------------------------------
def commit() -> str:
    """The short hash of the checked-out commit (``unknown`` outside a git work tree)."""
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    return done.stdout.strip() or "unknown"


def load_average() -> str:
    return ", ".join(f"{v:.1f}" for v in os.getloadavg())


def command_line(argv: list[str] | None = None) -> str:
    """The command that ran, as the README writes it: ``python benchmarks/NAME.py ARGS``."""
    argv = sys.argv if argv is None else argv
    script = Path(argv[0]).resolve()
    try:
        script = script.relative_to(ROOT)
    except ValueError:
        pass
    return " ".join(["python", str(script), *(shlex.quote(a) for a in argv[1:])])


def stamp(argv: list[str] | None = None) -> str:
    """The line that stamps a table in ``benchmarks/README.md``: commit, date, load and command.

    ``Measured at commit abc1234 (2026-12-24, 11:40 UTC, load average 1.2, 1.5, 1.9 on 2 cores), by
    `python benchmarks/NAME.py ARGS`:`` (the format ``tests/packaging/test_repository.py`` checks).
    """
    when = time.strftime("%Y-%m-%d, %H:%M UTC", time.gmtime())
    return (
        f"Measured at commit {commit()} ({when}, load average {load_average()} on {os.cpu_count()} cores), "
        f"by `{command_line(argv)}`:"
    )


def versions() -> str:
    """Python, CasADi, NumPy and SciPy versions and the machine, one line."""
    import casadi
    import numpy
    import scipy

    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"CasADi {casadi.__version__}, NumPy {numpy.__version__}, SciPy {scipy.__version__}"
    )


def machine() -> dict:
    """The machine record a ``results.json`` keeps (CPU, memory, versions, date, load at start)."""
    info = {
        "date": time.strftime("%Y-%m-%d %H:%M %Z"),
        "commit": commit(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "nproc": os.cpu_count(),
    }
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        info["cpu"] = next(
            (line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("Model name")), ""
        )
    except OSError:
        info["cpu"] = platform.processor()
    try:
        with open("/proc/meminfo") as fh:
            info["memory_gb"] = round(int(fh.readline().split()[1]) / 1024**2, 1)
    except OSError:
        pass
    info["load_average_start"] = os.getloadavg()
    import casadi
    import numpy
    import scipy

    info.update({"casadi": casadi.__version__, "numpy": numpy.__version__, "scipy": scipy.__version__})
    return info


def machine_line(meta: dict | None) -> list[str]:
    """The report's machine paragraph of a ``results.json``'s record."""
    if not meta:
        return []
    lines = [
        f"Machine: {meta.get('cpu')}, {meta.get('nproc')} cores, {meta.get('memory_gb')} GB; "
        f"Python {meta.get('python')}, CasADi {meta.get('casadi')}, NumPy {meta.get('numpy')}, "
        f"SciPy {meta.get('scipy')}; {meta.get('date')}; load average at start "
        f"{tuple(round(x, 1) for x in meta.get('load_average_start', ()))}"
    ]
    for again in meta.get("resumed", []):
        lines.append(
            f"Resumed {again.get('date')} (load average "
            f"{tuple(round(x, 1) for x in again.get('load_average_start', ()))}): "
            "the runs missing from the file were measured then."
        )
    return lines + [""]


# ------------------------------------------------------------------------------------------------
# fresh subprocesses with one BLAS thread and a budget
# ------------------------------------------------------------------------------------------------
def subprocess_env(pythonpath: bool = True, **extra: str) -> dict:
    """``os.environ`` with one BLAS thread and (``pythonpath``) this repository first on
    ``PYTHONPATH``; ``extra`` variables over it."""
    env = dict(os.environ)
    env.update(ONE_BLAS_THREAD)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    env.update(extra)
    return env


def run_command(command: list[str], budget: float | None, env: dict | None = None, cwd=ROOT):
    """``command`` in a subprocess (by default with one BLAS thread, from the repository root; ``cwd``
    None: this process's folder); ``None`` if it ran over ``budget`` seconds."""
    try:
        return subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=budget,
            env=env or subprocess_env(),
            cwd=None if cwd is None else str(cwd),
        )
    except subprocess.TimeoutExpired:
        return None


RESULT = "RESULT "


def worker_result(out: dict) -> None:
    """Print a worker's result as the line :func:`run_worker` reads."""
    print(RESULT + json.dumps(out), flush=True)


def run_worker(script: str | Path, arguments: list[str], budget: float, retries: int = 3) -> dict:
    """``python script --worker ARGUMENTS`` in a fresh process with one BLAS thread; its result dict.

    A run over ``budget`` seconds is killed and reported as ``{"status": "timeout", "timeout_s":
    budget}``; a crash as ``{"status": "error", "error": ..., "returncode": ...}``; a worker killed by
    a signal (not by the budget) is run again, up to ``retries`` times.
    """
    command = [sys.executable, str(Path(script).resolve()), "--worker", *arguments]
    for _attempt in range(retries):
        start = time.perf_counter()
        done = run_command(command, budget)
        wall = time.perf_counter() - start
        if done is None:
            return {"status": "timeout", "success": False, "timeout_s": budget, "wall_s": wall}
        lines = [line for line in done.stdout.splitlines() if line.startswith(RESULT)]
        if done.returncode == 0 and lines:
            return json.loads(lines[-1][len(RESULT) :])
        tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
        result = {
            "status": "error",
            "success": False,
            "error": " | ".join(tail),
            "returncode": done.returncode,
            "wall_s": wall,
        }
        if done.returncode >= 0:
            return result
        print(f"    worker killed by signal {-done.returncode}; retrying", flush=True)
    return result


def maxrss_mb() -> float:
    """The process's peak resident memory, MB (Linux reports KiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ------------------------------------------------------------------------------------------------
# solving as the command line does
# ------------------------------------------------------------------------------------------------
def suspension_or_name(example: str):
    """The suspension's Problem (built here), or the name of another registered example."""
    if example == "suspension":
        from dynopt_lite.examples.suspension import suspension_problem

        return suspension_problem()
    return example


def solve(problem, formulation, backend="casadi", nodes=None, solver=None, options=None, verify=True):
    """:func:`dynopt_lite.compare.solve_row` (the command line's settings); ``(row, solution)``."""
    from dynopt_lite.compare import solve_row

    return solve_row(problem, formulation, backend, nodes, solver, options=options, verify=verify)


def solve_record(solution) -> dict:
    """The fields every study reads from a Solution: status, iterations, times, cost, sizes."""
    stats = solution.stats
    return {
        "status": solution.status,
        "success": bool(solution.success),
        "nodes": solution.nodes,
        "iterations": int(stats["iterations"]),
        "build_s": float(stats["build_time_s"]),
        "solve_s": float(stats["wall_time_s"]),
        "cost": float(solution.cost),
        "n_variables": int(stats["n_variables"]),
    }


# ------------------------------------------------------------------------------------------------
# numbers and tables
# ------------------------------------------------------------------------------------------------
def fmt(value, spec: str = ".3g", missing: str = "-") -> str:
    """``format(value, spec)``; ``missing`` for None and NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return missing
    return format(value, spec)


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A Markdown table of string cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def fit_exponent(ns, values) -> float | None:
    """Least-squares slope of log(value) against log(n) over the positive values."""
    pts = [(math.log(n), math.log(v)) for n, v in zip(ns, values) if v is not None and v > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else None


# ------------------------------------------------------------------------------------------------
# results.json: every run keyed by its spec, medians over repeats
# ------------------------------------------------------------------------------------------------
def spec_key(spec: dict) -> str:
    parts = [
        spec["kind"],
        spec.get("formulation", ""),
        spec.get("solver", ""),
        spec.get("method", ""),
        str(spec["N"]),
        str(spec.get("nb", "")),
        json.dumps(spec.get("options", {}), sort_keys=True),
        str(spec.get("repeat", 0)),
    ]
    return "|".join(parts)


class ResultsFile:
    """The runs of a study, kept in a JSON file (``--out``) written after every run and resumable
    (``--resume``: runs already in the file are skipped). Other studies' runs in the file stay."""

    def __init__(self, path: str | None, resume: bool = False):
        self.path = Path(path) if path else None
        self.results, self.meta = {}, machine()
        if self.path and self.path.exists() and resume:
            data = json.loads(self.path.read_text())
            now = self.meta
            self.results, self.meta = data["results"], data.get("machine", now)
            self.meta.setdefault("resumed", []).append({k: now[k] for k in ("date", "load_average_start") if k in now})

    def save(self) -> None:
        if self.path:
            data = {"machine": self.meta, "argv": sys.argv[1:], "results": self.results}
            self.path.write_text(json.dumps(data, indent=1))

    def run(self, script, spec: dict, budget: float) -> dict:
        """The run of ``spec`` (from the file, or measured now by ``script --worker`` and saved)."""
        key = spec_key(spec)
        if key in self.results:
            return self.results[key]
        r = run_worker(script, [json.dumps(spec)], budget)
        r["spec"] = spec
        self.results[key] = r
        self.save()
        progress(spec, r)
        return r


def read_results(path: str) -> tuple[dict, dict | None]:
    data = json.loads(Path(path).read_text())
    return data["results"], data.get("machine")


def add_results_arguments(parser, report_help: str) -> None:
    """The options of a script that keeps its runs in a results JSON: ``--out``, ``--resume``,
    ``--report`` (``report_help`` says what it prints) and the hidden ``--worker`` of :func:`run_worker`."""
    parser.add_argument("--out", default=None, help="JSON file of all runs (written after every run)")
    parser.add_argument("--resume", action="store_true", help="skip runs already in --out")
    parser.add_argument("--report", default=None, help=report_help)
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)


def worker_or_report(args, measure, report) -> bool:
    """Run the ``--worker`` measurement (``measure(spec)``) or print the ``--report`` tables
    (``report(results, machine)``) when one of them was asked for; True when done."""
    if args.worker is not None:
        worker_result(measured_in_process(measure, json.loads(args.worker)))
        return True
    if args.report:
        print(report(*read_results(args.report)))
        return True
    return False


def progress(spec: dict, r: dict) -> None:
    label = " ".join(str(spec.get(k, "")) for k in ("kind", "formulation", "solver", "method", "N", "nb", "repeat"))
    t = r.get("solve_s", r.get("time_s", r.get("wall_s", 0.0)))
    print(
        f"  [{time.strftime('%H:%M:%S')}] {label}: {r.get('status')} {t:.3f} s "
        f"(iterations {r.get('iterations', '-')}, peak {r.get('peak_mb', float('nan')):.0f} MB)",
        flush=True,
    )


def median_result(runs: list[dict]) -> dict:
    ok = [r for r in runs if r.get("status") not in ("timeout", "error")]
    if not ok:
        return dict(runs[0]) if runs else {}
    out = dict(ok[0])
    numeric = [k for k, v in ok[0].items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    for k in numeric:
        out[k] = statistics.median(r[k] for r in ok if k in r)
    for sub in ("ipopt",):
        if sub in ok[0]:
            keys = [k for k, v in ok[0][sub].items() if isinstance(v, (int, float))]
            out[sub] = {k: statistics.median(r[sub][k] for r in ok if k in r.get(sub, {})) for k in keys}
    out["repeats"] = len(ok)
    out["runs_s"] = [round(r.get("solve_s", r.get("time_s", 0.0)), 4) for r in ok]
    return out


def grouped(results: dict) -> dict:
    """Median results by (kind, formulation, solver, method, N, nb, role)."""
    buckets = {}
    for r in results.values():
        if not isinstance(r, dict) or "spec" not in r:
            continue
        s = r["spec"]
        key = (
            s["kind"],
            s.get("formulation", ""),
            s.get("solver", ""),
            s.get("method", ""),
            s["N"],
            s.get("nb", 0),
            s.get("role", ""),
        )
        buckets.setdefault(key, []).append(r)
    return {k: median_result(v) for k, v in buckets.items()}


def per_iteration(r: dict, cpu: bool = False) -> float | None:
    """Seconds per iteration: IPOPT's run (without creating nlpsol) / iter_count, else solve / nit;
    ``cpu``: process time instead of wall time."""
    if not r or r.get("status") in ("timeout", "error") or not r.get("iterations"):
        return None
    ip = r.get("ipopt", {})
    key = "t_proc_total" if cpu else "t_wall_total"
    if key in ip and ip.get("iter_count"):
        return ip[key] / ip["iter_count"]
    total = r.get("solve_cpu_s") if cpu else r.get("solve_s")
    return total / r["iterations"] if total is not None else None


def measured_in_process(measure, spec: dict) -> dict:
    """``measure(spec)`` with its wall time and the process's peak memory and its growth over the
    memory after the imports (``peak_mb``, ``delta_mb``): what a ``--worker`` prints."""
    import casadi  # noqa: F401
    import numpy  # noqa: F401  (imports before the reference RSS)
    import scipy.optimize  # noqa: F401

    import dynopt_lite.api  # noqa: F401

    rss_imports = maxrss_mb()
    start = time.perf_counter()
    out = measure(spec)
    out["wall_s"] = time.perf_counter() - start
    peak = maxrss_mb()
    out["peak_mb"], out["delta_mb"] = peak, peak - rss_imports
    return out
