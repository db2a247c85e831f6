"""Performance benchmark of dynopt_lite on the 5-DOF suspension (issue "Performance").

For every formulation and backend/solver at N = 200, 400, 800, 1600 intervals (nodes = N + 1) it
measures build time, solve time, iterations, time per iteration and peak memory, and fits the
exponents of solve time and of time per iteration against N. In the same run it times the plain
CasADi Opti transcription of TR (:mod:`opti_baseline`) against the library's TR, checks that both
reach the same optimum, and measures the conventional formulation's gradient cost (direct versus
adjoint) as the number of design variables grows.

Every measurement runs in a fresh Python subprocess (``--worker``), so that
* peak memory is the process's ``resource.getrusage(RUSAGE_SELF).ru_maxrss``: it includes what
  CasADi, IPOPT, MUMPS and BLAS allocate in C/C++/Fortran, which ``tracemalloc`` cannot see (it only
  tracks Python's allocator, and slows Python code down while it traces). We report the peak RSS and
  its increase over the RSS right after the imports (``peak_mb`` and ``delta_mb``);
* a SciPy solve that exceeds ``--budget`` seconds is stopped by a timeout of its own subprocess
  (and reported as ``timeout``);
* no caches survive from one solve to the next.

Timings: ``build`` is the library's ``stats["build_time_s"]`` (transcription, initial guess,
tracing and scaling); ``solve`` is ``stats["wall_time_s"]`` (for CasADi: creating ``nlpsol`` and
the IPOPT run). For IPOPT the solver interface's record (``stats["timings"]``: the nlpsol's build and
call; ``stats["solver_stats"]``: CasADi's ``stats()``) gives time per iteration as ``t_wall_total / iter_count``,
and the split between CasADi's function evaluations (``t_wall_nlp_*``) and IPOPT's own work
(linear algebra, mostly MUMPS) is kept in the JSON. For SciPy time per iteration is solve / nit.
Each configuration is the median of ``--repeats`` runs (``--scipy-repeats`` for the slow SciPy
solves). Threads: ``OPENBLAS_NUM_THREADS = OMP_NUM_THREADS = 1`` in every subprocess.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/run.py --quick                 # smoke run, N = 100, 200
    PYTHONPATH=. python benchmarks/run.py --out benchmarks/results.json    # the full run
    PYTHONPATH=. python benchmarks/run.py --nodes 200,400 --formulations tr,cd --backends casadi
    PYTHONPATH=. python benchmarks/run.py --report benchmarks/results.json  # tables from a JSON file
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
SIMULTANEOUS = FORMULATIONS[1:]
#: (backend, solver) pairs; sqpmethod is opt-in (``--solvers``), practical on small problems only
SOLVER_PAIRS = {
    "ipopt": ("casadi", "ipopt"),
    "trust-constr": ("scipy", "trust-constr"),
    "slsqp": ("scipy", "slsqp"),
    "sqpmethod": ("casadi", "sqpmethod"),
}
DEFAULT_SOLVERS = ("ipopt", "trust-constr", "slsqp")
#: options pinned for the library-versus-baseline comparison, applied to BOTH sides: IPOPT relaxes
#: every bound by bound_relax_factor (1e-8) in the units the solver sees; the library's scaled
#: units make that relaxation 3e-5 of the suspension's limits (see README), the baseline's 1e-6,
#: so with the default the two reach optima 4e-4 apart. With 0 both solve the same constraints.
COMPARISON_OPTIONS = {"ipopt.bound_relax_factor": 0.0}
#: the conventional formulation's gradient study: design variables added in this order
GRADIENT_PARAMETERS = ("k1", "c1", "k2", "c2", "k3", "c3", "k4", "k5", "c4", "c5", "m1", "m2", "I", "m4", "m5", "d")
GRADIENT_NB = (1, 2, 4, 6, 8, 12, 16)


# ------------------------------------------------------------------------------------------------
# worker: one measurement in a fresh process
# ------------------------------------------------------------------------------------------------
def _maxrss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def _ipopt_stats(stats) -> dict:
    """IPOPT's split of the solve from the Solution's ``stats["timings"]`` and ``stats["solver_stats"]``
    (the solver interface's record of the nlpsol build and call and of CasADi's ``stats()``)."""
    timings, solver_stats = stats.get("timings", {}), stats.get("solver_stats", {})
    if not any(key.startswith("t_wall_nlp") for key in timings):
        return {}
    out = {
        "nlpsol_create_s": timings.get("build_s"),
        "t_wall_total": timings.get("run_s"),
        "t_proc_total": timings.get("run_cpu_s"),
    }
    for key, value in {**timings, **solver_stats}.items():
        if key.startswith(("t_wall_nlp", "t_proc_nlp", "n_call_nlp")) or key in ("iter_count", "return_status"):
            out[key] = value if isinstance(value, str) else float(value)
    callbacks = sum(v for k, v in out.items() if k.startswith("t_wall_nlp_"))
    out["callbacks_s"] = callbacks
    out["ipopt_internal_s"] = out["t_wall_total"] - callbacks
    return out


def _library(spec) -> dict:
    import numpy as np

    from dynopt_lite.api import solve
    from dynopt_lite.examples.suspension import suspension_problem

    problem = suspension_problem()
    cpu_start = time.process_time()
    profiler = None
    if spec.get("profile"):
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    sol = solve(problem, spec["formulation"], spec["N"] + 1, spec["backend"], spec["solver"], **spec.get("options", {}))
    cpu_total = time.process_time() - cpu_start
    if profiler is not None:
        profiler.disable()
    stats = sol.stats
    timings = stats.get("timings", {})
    solve_cpu = timings.get("build_cpu_s", 0.0) + timings.get("run_cpu_s", 0.0)
    out = {
        "status": sol.status,
        "success": bool(sol.success),
        "cost": float(sol.cost),
        "design": {k: float(v) for k, v in sol.design.items()},
        "iterations": int(stats["iterations"]),
        "build_s": float(stats["build_time_s"]),
        "solve_s": float(stats["wall_time_s"]),
        "n_variables": int(stats["n_variables"]),
        "n_equality": int(stats["n_equality"]),
        "n_inequality": int(stats["n_inequality"]),
        "jac_nnz": int(stats["jac_nnz"]),
        "solve_cpu_s": solve_cpu,
        "build_cpu_s": cpu_total - solve_cpu,
    }
    ipopt = _ipopt_stats(stats)
    if ipopt:
        out["ipopt"] = ipopt
    if spec.get("verify"):
        check = sol.verify()
        out["verify_peak"] = float(getattr(check, "peak", np.nan))
    if profiler is not None:
        out["profile"] = _profile_text(profiler)
    return out


def _profile_text(profiler, limit: int = 25) -> str:
    import io
    import pstats

    stream = io.StringIO()
    pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(limit)
    return stream.getvalue()


def _baseline(spec) -> dict:
    sys.path.insert(0, str(HERE))
    import opti_baseline

    r = opti_baseline.solve_baseline(spec["N"], spec.get("options", {}))
    return {
        "status": r["status"],
        "success": r["success"],
        "cost": r["cost"],
        "design": r["design"],
        "iterations": r["iterations"],
        "build_s": r["build_time_s"],
        "model_build_s": r["model_build_s"],
        "start_s": r["start_s"],
        "solve_s": r["solve_time_s"],
        "n_variables": r["n_variables"],
        "build_cpu_s": r["build_cpu_s"],
        "solve_cpu_s": r["solve_cpu_s"],
        "ipopt": {**r["ipopt_timing"], **r["n_calls"]},
    }


def _gradients(spec) -> dict:
    from dynopt_lite.examples.suspension import suspension_problem
    from dynopt_lite.formulations.conventional import design_gradients
    from dynopt_lite.problem import DesignVariable

    problem = suspension_problem()
    problem = problem.replace(design=_design_variables(problem, spec["nb"], DesignVariable))
    result = design_gradients(problem, nodes=spec["N"] + 1, method=spec["method"])
    return {
        "status": "ok",
        "success": True,
        "time_s": float(result.time_s),
        "simulations": int(result.simulations),
        "n_functions": int(1 + result.constraints.size),
        "nz": int(result.z.size),
    }


def _design_variables(problem, nb, DesignVariable):
    """The first nb of GRADIENT_PARAMETERS as design variables (the suspension's six keep their bounds)."""
    existing = {d.name: d for d in problem.design}
    params = problem.model.parameters
    out = []
    for name in GRADIENT_PARAMETERS[:nb]:
        if name in existing:
            out.append(existing[name])
        else:
            value = float(params[name])
            lower, upper = (0.5 * value, 1.5 * value) if value > 0 else (0.0, 1000.0)
            out.append(DesignVariable(name, lower, upper, value))
    return out


def worker(spec: dict) -> dict:
    import casadi  # noqa: F401
    import numpy  # noqa: F401  (imports before the reference RSS)
    import scipy.optimize  # noqa: F401

    import dynopt_lite.api  # noqa: F401

    rss_imports = _maxrss_mb()
    start = time.perf_counter()
    kind = spec["kind"]
    out = {"library": _library, "baseline": _baseline, "gradients": _gradients}[kind](spec)
    out["wall_s"] = time.perf_counter() - start
    peak = _maxrss_mb()
    out["peak_mb"], out["delta_mb"] = peak, peak - rss_imports
    return out


# ------------------------------------------------------------------------------------------------
# driver
# ------------------------------------------------------------------------------------------------
def _key(spec) -> str:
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


def run_spec(spec: dict, timeout: float) -> dict:
    """Run one measurement in a subprocess; a run over ``timeout`` s is killed and reported."""
    env = dict(os.environ)
    env.update(
        {
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
            "PYTHONPATH": os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p]),
        }
    )
    for _attempt in range(3):
        result = _run_once(spec, timeout, env)
        if result.get("returncode", 0) >= 0:  # killed by a signal (not by our timeout): retry
            return result
        print(f"    worker killed by signal {-result['returncode']}; retrying", flush=True)
    return result


def _run_once(spec, timeout, env) -> dict:
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(spec)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=str(ROOT),
        )
    except subprocess.TimeoutExpired:
        return {"status": "timeout", "success": False, "timeout_s": timeout, "wall_s": time.perf_counter() - start}
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        return {
            "status": "error",
            "success": False,
            "error": " | ".join(tail),
            "returncode": proc.returncode,
            "wall_s": time.perf_counter() - start,
        }
    return json.loads(lines[-1][len("RESULT ") :])


def machine() -> dict:
    info = {
        "date": time.strftime("%Y-%m-%d %H:%M %Z"),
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
    try:
        info["load_average_start"] = os.getloadavg()
    except OSError:
        pass
    import casadi
    import numpy
    import scipy

    info.update({"casadi": casadi.__version__, "numpy": numpy.__version__, "scipy": scipy.__version__})
    return info


def plan(args) -> list[dict]:
    """The list of measurement specs (without repeats). Order: IPOPT, the baseline comparison, the
    gradient study, then the SciPy solves from the cheapest (conventional; N = 200) to the most
    expensive (trust-constr at N = 400), so that a run stopped early still has the main tables."""
    nodes = [int(n) for n in args.nodes.split(",")]
    formulations = [f for f in args.formulations.split(",") if f]
    solvers = [s for s in args.solvers.split(",") if s]
    backends = set(args.backends.split(","))
    specs = []
    for solver in solvers:
        backend, solver_name = SOLVER_PAIRS[solver]
        if backend not in backends:
            continue
        for N in nodes:
            for f in formulations:
                if solver == "trust-constr" and N > args.trust_constr_max_n:
                    continue
                if solver == "slsqp" and f != "conventional" and N > args.slsqp_max_n:
                    continue
                if solver == "sqpmethod" and N > args.slsqp_max_n:
                    continue
                spec = {"kind": "library", "formulation": f, "backend": backend, "solver": solver_name, "N": N}
                if args.profile:
                    spec["profile"] = True
                specs.append(spec)
    extra = []
    if not args.no_baseline and "casadi" in backends:
        for N in nodes:
            extra.append({"kind": "comparison", "N": N})
    if not args.no_gradients:
        for nb in args.gradient_nb:
            for method in ("direct", "adjoint"):
                extra.append({"kind": "gradients", "method": method, "N": args.gradient_n, "nb": nb})
        for N in args.gradient_nodes:
            for method in ("direct", "adjoint"):
                if N != args.gradient_n:
                    extra.append({"kind": "gradients", "method": method, "N": N, "nb": 6})

    def priority(spec):
        if spec["kind"] != "library":
            return (1, 0, 0)
        if spec["backend"] == "casadi":
            return (0, 0, 0)
        simultaneous = spec["formulation"] != "conventional"
        return (2, int(simultaneous), spec["N"] if simultaneous else 0)

    return sorted(specs + extra, key=priority)  # sorted() is stable: the order within a class stays


def _median_result(runs: list[dict]) -> dict:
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


def execute(args, specs, results: dict, save) -> None:
    over_budget = {}  # (formulation, solver) -> smallest N that timed out: larger N are skipped
    for r in results.values():
        s = r.get("spec", {})
        if r.get("status") == "timeout" and s.get("kind") == "library":
            pair = (s["formulation"], s["solver"])
            over_budget[pair] = min(over_budget.get(pair, s["N"]), s["N"])
    for spec in specs:
        if spec["kind"] == "comparison":
            _comparison(args, spec["N"], results, save)
            continue
        if spec["kind"] == "library" and spec["N"] > over_budget.get((spec["formulation"], spec["solver"]), math.inf):
            print(
                f"  skip {spec['formulation']} {spec['solver']} N = {spec['N']}: a smaller N ran over the budget",
                flush=True,
            )
            continue
        repeats = args.repeats
        if spec["kind"] == "library" and spec["backend"] == "scipy" and spec["formulation"] != "conventional":
            repeats = args.scipy_repeats
        timeout = args.casadi_timeout
        if spec["kind"] == "library" and spec["backend"] == "scipy":
            timeout = args.slsqp_budget if spec["solver"] == "slsqp" else args.budget
        for i in range(repeats):
            s = dict(spec, repeat=i)
            key = _key(s)
            if key in results:
                continue
            r = run_spec(s, timeout)
            r["spec"] = s
            results[key] = r
            save()
            _progress(s, r)
            if r.get("status") in ("timeout", "error"):
                if r.get("status") == "timeout" and spec["kind"] == "library":
                    pair = (spec["formulation"], spec["solver"])
                    over_budget[pair] = min(over_budget.get(pair, spec["N"]), spec["N"])
                break  # do not repeat a solve that ran out of budget or failed


def _comparison(args, N, results, save):
    """Library TR versus the plain Opti baseline at N, interleaved repeats, same pinned options."""
    for i in range(args.baseline_repeats):
        for kind in ("library", "baseline"):
            s = {"kind": kind, "N": N, "options": COMPARISON_OPTIONS, "repeat": i, "role": "comparison"}
            if kind == "library":
                s.update({"formulation": "tr", "backend": "casadi", "solver": "ipopt"})
            key = _key(s)
            if key in results:
                continue
            r = run_spec(s, args.casadi_timeout)
            r["spec"] = s
            results[key] = r
            save()
            _progress(s, r)


def _progress(spec, r):
    label = " ".join(str(spec.get(k, "")) for k in ("kind", "formulation", "solver", "method", "N", "nb", "repeat"))
    t = r.get("solve_s", r.get("time_s", r.get("wall_s", 0.0)))
    print(
        f"  [{time.strftime('%H:%M:%S')}] {label}: {r.get('status')} {t:.3f} s "
        f"(iterations {r.get('iterations', '-')}, peak {r.get('peak_mb', float('nan')):.0f} MB)",
        flush=True,
    )


# ------------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------------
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
    return {k: _median_result(v) for k, v in buckets.items()}


def fit_exponent(ns, values) -> float | None:
    pts = [(math.log(n), math.log(v)) for n, v in zip(ns, values) if v is not None and v > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else None


def _fmt(v, spec=".3g"):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, spec)


def report(results: dict, meta: dict | None = None) -> str:
    g = grouped(results)
    ms = lambda v: v * 1e3 if v is not None else None  # noqa: E731
    lines = []
    if meta:
        lines.append(
            f"Machine: {meta.get('cpu')}, {meta.get('nproc')} cores, {meta.get('memory_gb')} GB; "
            f"Python {meta.get('python')}, CasADi {meta.get('casadi')}, NumPy {meta.get('numpy')}, "
            f"SciPy {meta.get('scipy')}; {meta.get('date')}; load average at start "
            f"{tuple(round(x, 1) for x in meta.get('load_average_start', ()))}"
        )
        for again in meta.get("resumed", []):
            lines.append(
                f"Resumed {again.get('date')} (load average {tuple(round(x, 1) for x in again.get('load_average_start', ()))}): "  # noqa: E501
                "the runs missing from the file were measured then."
            )
        lines.append("")
    # main table
    lines.append("### Every formulation and solver (median of the repeats; N intervals)")
    lines.append("")
    lines.append(
        "| formulation | solver | N | status | iter | build s | solve s | solve CPU s | ms/iter "
        "| CPU ms/iter | nlpsol create s | IPOPT internal % | peak MB | +MB | cost |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    lib = {k: v for k, v in g.items() if k[0] == "library" and k[6] == ""}
    order = {f: i for i, f in enumerate(FORMULATIONS)}
    solver_order = {"ipopt": 0, "sqpmethod": 1, "trust-constr": 2, "slsqp": 3}
    for key in sorted(lib, key=lambda k: (solver_order.get(k[2], 9), order.get(k[1], 9), k[4])):
        r = lib[key]
        ip = r.get("ipopt", {})
        internal = (100 * ip["ipopt_internal_s"] / ip["t_wall_total"]) if ip.get("t_wall_total") else None
        status = r.get("status", "")
        if status == "timeout":
            status = f"timeout > {r.get('timeout_s', 0):.0f} s"
        it = r.get("iterations")
        lines.append(
            f"| {key[1]} | {key[2]} | {key[4]} | {status} | {it if it is not None else '-'} "
            f"| {_fmt(r.get('build_s'))} | {_fmt(r.get('solve_s'))} | {_fmt(r.get('solve_cpu_s'))} "
            f"| {_fmt(ms(per_iteration(r)))} | {_fmt(ms(per_iteration(r, cpu=True)))} "
            f"| {_fmt(ip.get('nlpsol_create_s'))} | {_fmt(internal, '.0f')} "
            f"| {_fmt(r.get('peak_mb'), '.0f')} | {_fmt(r.get('delta_mb'), '.0f')} | {_fmt(r.get('cost'), '.6f')} |"
        )
    lines.append("")
    # exponents
    lines.append("### Fitted exponents against N (least squares on log-log over the converged N)")
    lines.append("")
    lines.append(
        "| formulation | solver | N measured | iterations | solve (wall) | solve (CPU) | per iteration (wall) "
        "| per iteration (CPU) | per iteration 200 -> 1600 (wall / CPU) |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|")
    pairs = sorted({(k[1], k[2]) for k in lib}, key=lambda p: (solver_order.get(p[1], 9), order.get(p[0], 9)))
    exponents = {}
    for f, s in pairs:
        rows = sorted(
            ((k[4], r) for k, r in lib.items() if k[1] == f and k[2] == s and r.get("success")), key=lambda x: x[0]
        )
        ns = [n for n, _ in rows]
        e_solve = fit_exponent(ns, [r["solve_s"] for _, r in rows])
        e_solve_cpu = fit_exponent(ns, [r.get("solve_cpu_s") for _, r in rows])
        e_iter = fit_exponent(ns, [per_iteration(r) for _, r in rows])
        e_iter_cpu = fit_exponent(ns, [per_iteration(r, cpu=True) for _, r in rows])
        two = two_cpu = None
        d = dict(rows)
        if 200 in d and 1600 in d:
            two = math.log(per_iteration(d[1600]) / per_iteration(d[200])) / math.log(8)
            two_cpu = math.log(per_iteration(d[1600], True) / per_iteration(d[200], True)) / math.log(8)
        exponents[(f, s)] = {
            "solve": e_solve,
            "solve_cpu": e_solve_cpu,
            "per_iteration": e_iter,
            "per_iteration_cpu": e_iter_cpu,
            "per_iteration_200_1600": two,
            "per_iteration_200_1600_cpu": two_cpu,
        }
        lines.append(
            f"| {f} | {s} | {','.join(map(str, ns)) or '-'} "
            f"| {','.join(str(r['iterations']) for _, r in rows) or '-'} "
            f"| {_fmt(e_solve, '.2f')} | {_fmt(e_solve_cpu, '.2f')} | {_fmt(e_iter, '.2f')} "
            f"| {_fmt(e_iter_cpu, '.2f')} | {_fmt(two, '.2f')} / {_fmt(two_cpu, '.2f')} |"
        )
    lines.append("")
    # comparison
    comp = {k[4]: {} for k in g if k[6] == "comparison"}
    for k, r in g.items():
        if k[6] == "comparison":
            comp[k[4]][k[0]] = r
    if comp:
        sys.path.insert(0, str(HERE))
        import opti_baseline

        lines.append(
            "### Library TR (CasADi/IPOPT) versus the plain Opti baseline "
            f"(both with {COMPARISON_OPTIONS}; median of the repeats; ratios = baseline / library)"
        )
        lines.append("")
        lines.append(
            "| N | library iter | library build s | library solve s | library total s | baseline iter "
            "| baseline build s | baseline solve s | baseline total s | total ratio | total ratio (CPU) "
            "| solve ratio | per-iteration ratio (wall / CPU) | optimum rel. diff |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for N in sorted(comp):
            L, B = comp[N].get("library"), comp[N].get("baseline")
            if not L or not B or "solve_s" not in L or "solve_s" not in B:
                status = " / ".join(f"{k} {v.get('status')}" for k, v in comp[N].items())
                lines.append(f"| {N} | {status} |" + " |" * 12)
                continue
            lt, bt = L["build_s"] + L["solve_s"], B["build_s"] + B["solve_s"]
            lc, bc = L["build_cpu_s"] + L["solve_cpu_s"], B["build_cpu_s"] + B["solve_cpu_s"]
            diff = opti_baseline.relative_difference(B, L) if L.get("success") and B.get("success") else None

            def pi(cpu, B=B, L=L):
                b, l_ = per_iteration(B, cpu), per_iteration(L, cpu)
                return b / l_ if b and l_ else None

            lines.append(
                f"| {N} | {L['iterations']} | {_fmt(L['build_s'])} | {_fmt(L['solve_s'])} | {_fmt(lt)} "
                f"| {B['iterations']} | {_fmt(B['build_s'])} | {_fmt(B['solve_s'])} | {_fmt(bt)} "
                f"| {_fmt(bt / lt, '.2f')} | {_fmt(bc / lc, '.2f')} | {_fmt(B['solve_s'] / L['solve_s'], '.2f')} "
                f"| {_fmt(pi(False), '.2f')} / {_fmt(pi(True), '.2f')} | {_fmt(diff, '.1e')} |"
            )
        lines.append("")
    # gradients
    grads = {k: r for k, r in g.items() if k[0] == "gradients"}
    if grads:
        lines.append(
            "### Conventional formulation: gradient cost, direct versus adjoint (values and gradients of "
            "all m = 1 + n_g functions, one Newmark simulation)"
        )
        lines.append("")
        lines.append("| N | nb | functions m | direct s | adjoint s | adjoint / direct | direct +MB | adjoint +MB |")
        lines.append("|---|---|---|---|---|---|---|---|")
        for N, nb in sorted({(k[4], k[5]) for k in grads}):
            d = grads.get(("gradients", "", "", "direct", N, nb, ""))
            a = grads.get(("gradients", "", "", "adjoint", N, nb, ""))
            dt, at = (d or {}).get("time_s"), (a or {}).get("time_s")
            m = (d or a or {}).get("n_functions")
            lines.append(
                f"| {N} | {nb} | {m if m else '-'} | {_fmt(dt) if dt else (d or {}).get('status', '-')} "
                f"| {_fmt(at) if at else (a or {}).get('status', '-')} "
                f"| {_fmt(at / dt if at and dt else None, '.1f')} | {_fmt((d or {}).get('delta_mb'), '.0f')} "
                f"| {_fmt((a or {}).get('delta_mb'), '.0f')} |"
            )
        lines.append("")
    lines.extend(targets(g, exponents))
    for key, r in sorted((k, r) for k, r in lib.items() if r.get("profile")):
        lines.append(f"### cProfile: {key[1]} {key[2]} N = {key[4]} (top functions by own time)")
        lines.append("")
        lines.append("```")
        lines.extend(_profile_rows(r["profile"]))
        lines.append("```")
        lines.append("")
    return "\n".join(lines)


def _profile_rows(text: str, limit: int = 18) -> list[str]:
    rows = text.splitlines()
    start = next((i for i, line in enumerate(rows) if line.strip().startswith("ncalls")), 0)
    head = [line.strip() for line in rows[:start] if "function calls" in line]
    return head + rows[start : start + 1 + limit]


def targets(g, exponents) -> list[str]:
    lines = ["### Targets", ""]
    comp_L = g.get(("library", "tr", "ipopt", "", 800, 0, "comparison"))
    comp_B = g.get(("baseline", "", "", "", 800, 0, "comparison"))
    if comp_L and comp_B and "solve_s" in comp_L and "solve_s" in comp_B:
        ratio = (comp_B["build_s"] + comp_B["solve_s"]) / (comp_L["build_s"] + comp_L["solve_s"])
        ratio_cpu = (comp_B["build_cpu_s"] + comp_B["solve_cpu_s"]) / (comp_L["build_cpu_s"] + comp_L["solve_cpu_s"])
        lines.append(
            f"* TR at N = 800, plain Opti baseline / library (build + solve): {ratio:.2f}x wall, "
            f"{ratio_cpu:.2f}x CPU -> {'MET' if min(ratio, ratio_cpu) >= 2 else 'NOT MET'} (target >= 2x)"
        )
    for f in SIMULTANEOUS:
        e = exponents.get((f, "ipopt"))
        if e and e.get("per_iteration_200_1600") is not None:
            v, c = e["per_iteration_200_1600"], e["per_iteration_200_1600_cpu"]
            lines.append(
                f"* {f}: time per IPOPT iteration ~ N^{v:.2f} wall, N^{c:.2f} CPU between N = 200 and 1600 "
                f"(fit over all N: N^{_fmt(e['per_iteration'], '.2f')} / N^{_fmt(e['per_iteration_cpu'], '.2f')}) "
                f"-> {'MET' if max(v, c) <= 1.2 else 'NOT MET'} (target <= 1.2)"
            )
    for f in SIMULTANEOUS:
        tc = g.get(("library", f, "trust-constr", "", 200, 0, ""))
        ip = g.get(("library", f, "ipopt", "", 200, 0, ""))
        if tc and ip and ip.get("solve_s"):
            if tc.get("status") == "timeout":
                lines.append(f"* {f}: trust-constr at N = 200 over the budget ({tc.get('timeout_s'):.0f} s) -> NOT MET")
            elif "solve_s" in tc:
                ratio = tc["solve_s"] / ip["solve_s"]
                ratio_cpu = tc["solve_cpu_s"] / ip["solve_cpu_s"]
                lines.append(
                    f"* {f}: trust-constr / IPOPT solve time at N = 200 = {ratio:.0f}x wall, {ratio_cpu:.0f}x CPU "
                    f"({tc['iterations']} vs {ip['iterations']} iterations, status {tc['status']}; per "
                    f"iteration {per_iteration(tc, True) / per_iteration(ip, True):.0f}x CPU) -> "
                    f"{'MET' if max(ratio, ratio_cpu) <= 20 else 'NOT MET'} (target <= 20x)"
                )
    lines.append("")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description="dynopt_lite performance benchmark (suspension)")
    parser.add_argument("--nodes", default="200,400,800,1600", help="comma-separated N (intervals)")
    parser.add_argument("--formulations", default=",".join(FORMULATIONS))
    parser.add_argument("--backends", default="casadi,scipy")
    parser.add_argument(
        "--solvers", default=",".join(DEFAULT_SOLVERS), help=f"comma-separated, of {', '.join(SOLVER_PAIRS)}"
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: N = 100, 200; one repeat")
    parser.add_argument("--budget", type=float, default=900.0, help="seconds per SciPy solve (then killed)")
    parser.add_argument(
        "--slsqp-budget",
        type=float,
        default=300.0,
        help="seconds per SLSQP solve (dense: 'only where it finishes in a few minutes')",
    )
    parser.add_argument("--casadi-timeout", type=float, default=3600.0, help="seconds per CasADi solve")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of each library solve (median)")
    parser.add_argument(
        "--baseline-repeats",
        type=int,
        default=3,
        help="interleaved repeats of library TR and the Opti baseline (median)",
    )
    parser.add_argument(
        "--scipy-repeats",
        type=int,
        default=1,
        help="repeats of SciPy solves of simultaneous formulations (minutes each)",
    )
    parser.add_argument("--trust-constr-max-n", type=int, default=400)
    parser.add_argument("--slsqp-max-n", type=int, default=200)
    parser.add_argument("--gradient-n", type=int, default=200, help="N of the direct/adjoint study over nb")
    parser.add_argument("--gradient-nb", default=",".join(map(str, GRADIENT_NB)))
    parser.add_argument("--gradient-nodes", default="100,200,400,800", help="N of the direct/adjoint study at nb = 6")
    parser.add_argument(
        "--profile",
        action="store_true",
        help="cProfile every library solve (slows Python code); top functions in the JSON and report",
    )
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--no-gradients", action="store_true")
    parser.add_argument("--out", default=None, help="JSON file of all runs (written after every run)")
    parser.add_argument("--resume", action="store_true", help="skip runs already in --out")
    parser.add_argument("--report", default=None, help="print the tables of a results JSON and exit")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker is not None:
        print("RESULT " + json.dumps(worker(json.loads(args.worker))), flush=True)
        return
    if args.report:
        data = json.loads(Path(args.report).read_text())
        print(report(data["results"], data.get("machine")))
        return
    if args.quick:
        args.nodes = "100,200" if args.nodes == parser.get_default("nodes") else args.nodes
        args.repeats = args.baseline_repeats = 1
        args.gradient_nb, args.gradient_nodes, args.gradient_n = "1,6,16", "100", 100
        args.budget = min(args.budget, 300.0)
        args.casadi_timeout = min(args.casadi_timeout, 180.0)  # N = 100 is under-resolved: see README
    args.gradient_nb = [int(x) for x in str(args.gradient_nb).split(",") if x]
    args.gradient_nodes = [int(x) for x in str(args.gradient_nodes).split(",") if x]

    results, meta = {}, machine()
    out = Path(args.out) if args.out else None
    if out and args.resume and out.exists():
        data = json.loads(out.read_text())
        now = meta
        results, meta = data["results"], data.get("machine", meta)
        meta.setdefault("resumed", []).append({k: now[k] for k in ("date", "load_average_start") if k in now})

    def save():
        if out:
            out.write_text(json.dumps({"machine": meta, "argv": sys.argv[1:], "results": results}, indent=1))

    specs = plan(args)
    print(f"{len(specs)} configurations; machine: {meta}", flush=True)
    start = time.perf_counter()
    execute(args, specs, results, save)
    meta["elapsed_s"] = time.perf_counter() - start
    save()
    print()
    print(report(results, meta))


if __name__ == "__main__":
    main()
