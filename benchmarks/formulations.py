"""Every formulation on each solver against the grid: the suspension at N = 200, 400, 800, 1600 intervals.

For every formulation and solver (IPOPT and SLSQP by default; sqpmethod and trust-constr on request,
trust-constr's own study being ``scipy_path.py``) it measures build time, solve time, iterations, time
per iteration and peak memory, fits the exponents of solve time and of time per iteration against N,
and splits an IPOPT iteration's time between CasADi's function evaluations and IPOPT's own work
(benchmarks/README.md, "Every formulation on IPOPT", "Time per IPOPT iteration: where it goes",
"SLSQP").

Every measurement runs in a fresh Python subprocess (``--worker``, :func:`common.run_worker`), so that
* peak memory is the process's ``resource.getrusage(RUSAGE_SELF).ru_maxrss``: it includes what
  CasADi, IPOPT, MUMPS and BLAS allocate in C/C++/Fortran, which ``tracemalloc`` cannot see. We
  report the peak RSS and its increase over the RSS right after the imports (``peak_mb``, ``delta_mb``);
* a SciPy solve that exceeds ``--budget`` (SLSQP: ``--slsqp-budget``) seconds is stopped by a timeout
  of its own subprocess (reported as ``timeout``), and larger N of that pair are skipped;
* no caches survive from one solve to the next; one BLAS thread (:data:`common.ONE_BLAS_THREAD`).

Timings are the library's own record: ``build`` is ``stats["build_time_s"]`` (transcription, initial
guess, tracing and scaling); ``solve`` is ``stats["wall_time_s"]``. For IPOPT the solver interface's
record (``stats["timings"]``: the nlpsol's build and call; ``stats["solver_stats"]``: CasADi's
``stats()``) gives time per iteration as ``t_wall_total / iter_count`` and the split between CasADi's
function evaluations (``t_wall_nlp_*``) and IPOPT's own work (linear algebra, mostly MUMPS). For
SciPy time per iteration is solve / nit. Each configuration is the median of ``--repeats`` runs
(``--scipy-repeats`` for the slow SciPy solves of the simultaneous formulations).

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/formulations.py --quick --solvers ipopt   # smoke run, N = 100, 200
    PYTHONPATH=. python benchmarks/formulations.py --out benchmarks/results.json --resume --solvers ipopt \\
        --repeats 1                                                          # the IPOPT rows
    PYTHONPATH=. python benchmarks/formulations.py --out benchmarks/results.json --resume --solvers slsqp \\
        --repeats 1 --slsqp-budget 90                                        # the SLSQP rows
    PYTHONPATH=. python benchmarks/formulations.py --report benchmarks/results.json   # tables from the JSON
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import common

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
SIMULTANEOUS = FORMULATIONS[1:]
#: (backend, solver) pairs; sqpmethod is practical on small problems only
SOLVER_PAIRS = {
    "ipopt": ("casadi", "ipopt"),
    "trust-constr": ("scipy", "trust-constr"),
    "slsqp": ("scipy", "slsqp"),
    "sqpmethod": ("casadi", "sqpmethod"),
}
DEFAULT_SOLVERS = ("ipopt", "slsqp")
SOLVER_ORDER = {"ipopt": 0, "sqpmethod": 1, "trust-constr": 2, "slsqp": 3}


# ------------------------------------------------------------------------------------------------
# worker: one solve in a fresh process
# ------------------------------------------------------------------------------------------------
def ipopt_split(stats) -> dict:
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


def library_solve(spec) -> dict:
    """One ``dl.solve`` of the suspension; the record of its stats (and a cProfile if asked)."""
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
    ipopt = ipopt_split(stats)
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


# ------------------------------------------------------------------------------------------------
# driver
# ------------------------------------------------------------------------------------------------
def plan(args) -> list[dict]:
    """The measurement specs (without repeats), CasADi first, then the SciPy solves from the cheapest
    (conventional) to the most expensive, so that a run stopped early still has the main tables."""
    nodes = [int(n) for n in args.nodes.split(",")]
    formulations = [f for f in args.formulations.split(",") if f]
    solvers = [s for s in args.solvers.split(",") if s]
    unknown = sorted(set(solvers) - set(SOLVER_PAIRS))
    if unknown:
        raise SystemExit(f"--solvers: unknown {', '.join(unknown)}; allowed: {', '.join(SOLVER_PAIRS)}")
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

    def priority(spec):
        if spec["backend"] == "casadi":
            return (0, 0, 0)
        simultaneous = spec["formulation"] != "conventional"
        return (1, int(simultaneous), spec["N"] if simultaneous else 0)

    return sorted(specs, key=priority)  # sorted() is stable: the order within a class stays


def execute(args, specs, store: common.ResultsFile) -> None:
    over_budget = {}  # (formulation, solver) -> smallest N that timed out: larger N are skipped
    for r in store.results.values():
        s = r.get("spec", {})
        if r.get("status") == "timeout" and s.get("kind") == "library":
            pair = (s["formulation"], s["solver"])
            over_budget[pair] = min(over_budget.get(pair, s["N"]), s["N"])
    for spec in specs:
        pair = (spec["formulation"], spec["solver"])
        if spec["N"] > over_budget.get(pair, math.inf):
            print(f"  skip {pair[0]} {pair[1]} N = {spec['N']}: a smaller N ran over the budget", flush=True)
            continue
        scipy = spec["backend"] == "scipy"
        repeats = args.scipy_repeats if scipy and spec["formulation"] != "conventional" else args.repeats
        timeout = (args.slsqp_budget if spec["solver"] == "slsqp" else args.budget) if scipy else args.casadi_timeout
        for i in range(repeats):
            r = store.run(__file__, dict(spec, repeat=i), timeout)
            if r.get("status") in ("timeout", "error"):
                if r.get("status") == "timeout":
                    over_budget[pair] = min(over_budget.get(pair, spec["N"]), spec["N"])
                break  # do not repeat a solve that ran out of budget or failed


# ------------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------------
def library_rows(g: dict) -> dict:
    """The grouped runs of this study (not the baseline comparison's library runs)."""
    return {k: v for k, v in g.items() if k[0] == "library" and k[6] == ""}


def exponents_of(lib: dict) -> dict:
    order = {f: i for i, f in enumerate(FORMULATIONS)}
    pairs = sorted({(k[1], k[2]) for k in lib}, key=lambda p: (SOLVER_ORDER.get(p[1], 9), order.get(p[0], 9)))
    out = {}
    for f, s in pairs:
        rows = sorted(
            ((k[4], r) for k, r in lib.items() if k[1] == f and k[2] == s and r.get("success")), key=lambda x: x[0]
        )
        ns = [n for n, _ in rows]
        d = dict(rows)
        two = two_cpu = None
        if 200 in d and 1600 in d:
            per = common.per_iteration
            two = math.log(per(d[1600]) / per(d[200])) / math.log(8)
            two_cpu = math.log(per(d[1600], True) / per(d[200], True)) / math.log(8)
        out[(f, s)] = {
            "rows": rows,
            "solve": common.fit_exponent(ns, [r["solve_s"] for _, r in rows]),
            "solve_cpu": common.fit_exponent(ns, [r.get("solve_cpu_s") for _, r in rows]),
            "per_iteration": common.fit_exponent(ns, [common.per_iteration(r) for _, r in rows]),
            "per_iteration_cpu": common.fit_exponent(ns, [common.per_iteration(r, cpu=True) for _, r in rows]),
            "per_iteration_200_1600": two,
            "per_iteration_200_1600_cpu": two_cpu,
        }
    return out


def report(results: dict, meta: dict | None = None) -> str:
    fmt, per_iteration = common.fmt, common.per_iteration
    ms = lambda v: v * 1e3 if v is not None else None  # noqa: E731
    lib = library_rows(common.grouped(results))
    lines = common.machine_line(meta)
    lines += ["### Every formulation and solver (median of the repeats; N intervals)", ""]
    header = (
        "formulation | solver | N | status | iter | build s | solve s | solve CPU s | ms/iter | CPU ms/iter "
        "| nlpsol create s | IPOPT internal % | peak MB | +MB | cost"
    ).split(" | ")
    rows = []
    order = {f: i for i, f in enumerate(FORMULATIONS)}
    for key in sorted(lib, key=lambda k: (SOLVER_ORDER.get(k[2], 9), order.get(k[1], 9), k[4])):
        r = lib[key]
        ip = r.get("ipopt", {})
        internal = (100 * ip["ipopt_internal_s"] / ip["t_wall_total"]) if ip.get("t_wall_total") else None
        status = r.get("status", "")
        if status == "timeout":
            status = f"timeout > {r.get('timeout_s', 0):.0f} s"
        it = r.get("iterations")
        rows.append(
            [key[1], key[2], key[4], status, it if it is not None else "-", fmt(r.get("build_s"))]
            + [fmt(r.get("solve_s")), fmt(r.get("solve_cpu_s")), fmt(ms(per_iteration(r)))]
            + [fmt(ms(per_iteration(r, cpu=True)))]
            + [fmt(ip.get("nlpsol_create_s")), fmt(internal, ".0f"), fmt(r.get("peak_mb"), ".0f")]
            + [fmt(r.get("delta_mb"), ".0f"), fmt(r.get("cost"), ".6f")]
        )
    lines += [common.markdown_table(header, rows), ""]
    exponents = exponents_of(lib)
    lines += ["### Fitted exponents against N (least squares on log-log over the converged N)", ""]
    header = (
        "formulation | solver | N measured | iterations | solve (wall) | solve (CPU) | per iteration (wall) "
        "| per iteration (CPU) | per iteration 200 -> 1600 (wall / CPU)"
    ).split(" | ")
    rows = []
    for (f, s), e in exponents.items():
        measured = ",".join(str(n) for n, _ in e["rows"]) or "-"
        iterations = ",".join(str(r["iterations"]) for _, r in e["rows"]) or "-"
        two = f"{fmt(e['per_iteration_200_1600'], '.2f')} / {fmt(e['per_iteration_200_1600_cpu'], '.2f')}"
        rows.append(
            [f, s, measured, iterations, fmt(e["solve"], ".2f"), fmt(e["solve_cpu"], ".2f")]
            + [fmt(e["per_iteration"], ".2f"), fmt(e["per_iteration_cpu"], ".2f"), two]
        )
    lines += [common.markdown_table(header, rows), ""]
    lines += split_table(lib)
    lines += targets(exponents)
    for key, r in sorted((k, r) for k, r in lib.items() if r.get("profile")):
        lines += [f"### cProfile: {key[1]} {key[2]} N = {key[4]} (top functions by own time)", "", "```"]
        lines += _profile_rows(r["profile"]) + ["```", ""]
    return "\n".join(lines)


def split_table(lib: dict) -> list[str]:
    """Per IPOPT iteration (ms): CasADi's function evaluations and IPOPT's own work, at the smallest and
    the largest N of each simultaneous formulation, and their exponents between those two N."""
    rows = []
    for f in SIMULTANEOUS:
        runs = sorted((k[4], r) for k, r in lib.items() if k[1] == f and k[2] == "ipopt" and r.get("success"))
        runs = [(n, r["ipopt"]) for n, r in runs if r.get("ipopt", {}).get("iter_count")]
        if len(runs) < 2:
            continue
        ns = [n for n, _ in runs]
        ends = lambda n, v: common.fit_exponent([n[0], n[-1]], [v[0], v[-1]])  # noqa: E731
        evaluations = [ip["callbacks_s"] / ip["iter_count"] for _, ip in runs]
        internal = [ip["ipopt_internal_s"] / ip["iter_count"] for _, ip in runs]
        rows.append(
            [f, f"{1e3 * evaluations[0]:.2f}", f"{1e3 * internal[0]:.3g}", f"{1e3 * evaluations[-1]:.3g}"]
            + [f"{1e3 * internal[-1]:.3g}", common.fmt(ends(ns, evaluations), ".2f")]
            + [common.fmt(ends(ns, internal), ".2f")]
        )
    if not rows:
        return []
    lo = min(k[4] for k in lib)
    hi = max(k[4] for k in lib)
    header = [
        "formulation",
        f"evaluations N={lo}",
        f"IPOPT internal N={lo}",
        f"evaluations N={hi}",
        f"IPOPT internal N={hi}",
        "exponent, evaluations",
        "exponent, IPOPT internal",
    ]
    title = "### Time per IPOPT iteration: CasADi's evaluations against IPOPT's own work (ms per iteration)"
    return [title, "", common.markdown_table(header, rows), ""]


def _profile_rows(text: str, limit: int = 18) -> list[str]:
    rows = text.splitlines()
    start = next((i for i, line in enumerate(rows) if line.strip().startswith("ncalls")), 0)
    head = [line.strip() for line in rows[:start] if "function calls" in line]
    return head + rows[start : start + 1 + limit]


def targets(exponents) -> list[str]:
    lines = []
    for f in SIMULTANEOUS:
        e = exponents.get((f, "ipopt"))
        if e and e.get("per_iteration_200_1600") is not None:
            v, c = e["per_iteration_200_1600"], e["per_iteration_200_1600_cpu"]
            lines.append(
                f"* {f}: time per IPOPT iteration ~ N^{v:.2f} wall, N^{c:.2f} CPU between N = 200 and 1600 "
                f"(fit over all N: N^{common.fmt(e['per_iteration'], '.2f')} / "
                f"N^{common.fmt(e['per_iteration_cpu'], '.2f')}) -> {'MET' if max(v, c) <= 1.2 else 'NOT MET'} "
                "(target <= 1.2)"
            )
    return ["### Targets", "", *lines, ""] if lines else []


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
        "--scipy-repeats", type=int, default=1, help="repeats of SciPy solves of simultaneous formulations"
    )
    parser.add_argument("--trust-constr-max-n", type=int, default=400)
    parser.add_argument("--slsqp-max-n", type=int, default=200)
    parser.add_argument(
        "--profile",
        action="store_true",
        help="cProfile every library solve (slows Python code); top functions in the JSON and report",
    )
    common.add_results_arguments(parser, "print the tables of a results JSON and exit")
    args = parser.parse_args(argv)

    if common.worker_or_report(args, library_solve, report):
        return
    if args.quick:
        args.nodes = "100,200" if args.nodes == parser.get_default("nodes") else args.nodes
        args.repeats = 1
        args.budget = min(args.budget, 300.0)
        args.casadi_timeout = min(args.casadi_timeout, 180.0)  # N = 100 is under-resolved: see README
    print(common.stamp(), flush=True)
    store = common.ResultsFile(args.out, args.resume)
    specs = plan(args)
    print(f"{len(specs)} configurations; machine: {store.meta}", flush=True)
    start = time.perf_counter()
    execute(args, specs, store)
    store.meta["elapsed_s"] = time.perf_counter() - start
    store.save()
    print()
    print(report(store.results, store.meta))


if __name__ == "__main__":
    sys.exit(main())
