"""The plain baseline: the suspension benchmark's TR transcription written straightforwardly with
CasADi's ``Opti`` stack, as a user who has read the benchmark specification
(``docs/suspension_5dof.md``) and the CasADi documentation would write it.

It is *not* part of the library and shares none of its code paths: no dynopt_lite formulation, no
scaling, no xp namespace, no SX tracing. Only the **numbers** come from the library's data file and
model object (``Suspension.parameters``, ``suspension_limits``, the design bounds and start), so no
value is written twice. The equations are written plainly here:

    x = (q, qd) in R^10 at the N + 1 grid points t_k = k h, h = T / N
    qdd = M^-1 (F(t) - C(p) qd - K(p) q),  K = D^T diag(k) D,  C = D^T diag(c) D   (spec, "Model")
    x_{k+1} = x_k + h/2 (f(t_k, x_k, p) + f(t_{k+1}, x_{k+1}, p))                  (trapezoidal rule)
    x_0 = 0
    minimize beta  s.t.  -beta <= zdd1(t_k) <= beta,  |D q_k - y(t_k)| <= limits,  static sags,
                          simple bounds on p

Everything is ``MX`` (Opti's default), one ``opti.subject_to`` per interval and per grid point.

Pinned so that the comparison with the library is like for like:
* start: the response of the starting design simulated by ``scipy.integrate.solve_ivp`` (DOP853,
  rtol 1e-8, atol 1e-10, max_step T/200, the library's "simulation" guess settings), the starting
  design, beta = max_k |zdd1(t_k)|;
* IPOPT options: the library's tolerances ``tol = 1e-8``, ``max_iter = 3000`` and silent output; all
  other IPOPT options at IPOPT's defaults (a plain user sets nothing else: in particular no
  ``mumps_scaling`` and no variable scaling; IPOPT's own gradient-based scaling stays on).

``solve_baseline`` times the model build (Opti calls), the start and the solve separately;
``check_against_library`` asserts the same optimum as the library's TR within 1e-6 relative.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/opti_baseline.py --nodes 200      # a one-off check, in this process
    PYTHONPATH=. python benchmarks/opti_baseline.py --compare --nodes 200,400,800,1600 --repeats 3 \\
        --out benchmarks/results.json --resume                     # the comparison study
    PYTHONPATH=. python benchmarks/opti_baseline.py --report benchmarks/results.json

``--compare`` times the library's TR (CasADi, IPOPT) and this baseline at each N in fresh processes
with one BLAS thread (:func:`common.run_worker`), the repeats interleaved, both with
:data:`COMPARISON_OPTIONS`, and prints the table of benchmarks/README.md, "Library TR against the
plain Opti baseline", and the target (the baseline at least 2x the library's build + solve time at
N = 800).
"""

from __future__ import annotations

import argparse
import math
import time

import casadi as ca
import common
import numpy as np
from scipy.integrate import solve_ivp

from dynopt_lite.examples.suspension import suspension_limits, suspension_problem

#: IPOPT options of the baseline: the library's tolerances (solvers/casadi_backend.IPOPT_DEFAULTS),
#: everything else IPOPT's default.
BASELINE_IPOPT = {
    "ipopt.tol": 1e-8,
    "ipopt.max_iter": 3000,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": 0,
    "record_time": True,
}  # record_time: timings in stats(), no output


def _numbers():
    """Every number of the benchmark, read from the library's data file via its model object."""
    problem = suspension_problem()
    model = problem.model
    par = dict(model.parameters)
    limits = suspension_limits(model)
    lower, upper = problem.design_bounds()
    return {
        "par": par,
        "limits": limits,
        "lower": lower,
        "upper": upper,
        "start": problem.design_start(),
        "names": problem.design_names,
        "T": problem.horizon,
    }


def road(t, par):
    """Road height and rate under the front and rear wheel, (y_f, y_r, dy_f, dy_r), written plainly."""
    v, h, Lb, x0, L = par["v"], par["h"], par["Lb"], par["x0"], par["a"] + par["b"]

    def bump(x):
        inside = (x >= x0) & (x <= x0 + Lb)
        y = np.where(inside, h / 2 * (1 - np.cos(2 * math.pi * (x - x0) / Lb)), 0.0)
        dy = np.where(inside, h / 2 * 2 * math.pi / Lb * np.sin(2 * math.pi * (x - x0) / Lb), 0.0)
        return y, dy

    y_f, s_f = bump(v * t)
    y_r, s_r = bump(v * t - L)
    return y_f, y_r, v * s_f, v * s_r


def matrices(par):
    """M and D (numeric) of the spec: delta = D q - y."""
    a, b, d = par["a"], par["b"], par["d"]
    M = np.diag([par["m1"], par["m2"], par["I"], par["m4"], par["m5"]])
    D = np.array(
        [[1, -1, -d, 0, 0], [0, 1, a, -1, 0], [0, 1, -b, 0, -1], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]], dtype=float
    )
    return M, D


def _simulate_start(nums, N):
    """The start: response of the starting design on the grid (plain solve_ivp), beta0."""
    par = dict(nums["par"])
    par.update(dict(zip(nums["names"], nums["start"])))
    M, D = matrices(par)
    kvec = np.array([par[k] for k in ("k1", "k2", "k3", "k4", "k5")])
    cvec = np.array([par[c] for c in ("c1", "c2", "c3", "c4", "c5")])
    K, C = D.T @ np.diag(kvec) @ D, D.T @ np.diag(cvec) @ D
    Minv = np.linalg.inv(M)

    def accel(t, q, qd):
        y_f, y_r, dy_f, dy_r = road(np.atleast_1d(t), par)
        y = np.zeros((5, y_f.size))
        y[3], y[4] = y_f, y_r
        dy = np.zeros((5, y_f.size))
        dy[3], dy[4] = dy_f, dy_r
        F = D.T @ (np.diag(kvec) @ y + np.diag(cvec) @ dy)
        return Minv @ (F - C @ qd - K @ q)

    def rhs(t, x):
        q, qd = x[:5, None], x[5:, None]
        return np.concatenate([x[5:], accel(t, q, qd)[:, 0]])

    T = nums["T"]
    ode = solve_ivp(
        rhs, (0.0, T), np.zeros(10), method="DOP853", rtol=1e-8, atol=1e-10, dense_output=True, max_step=T / 200
    )
    t = np.linspace(0.0, T, N + 1)
    X = ode.sol(t)
    zdd1 = accel(t, X[:5], X[5:])[0]
    return X, float(np.max(np.abs(zdd1)))


def build_opti(N: int, options: dict | None = None):
    """The Opti problem of TR on N intervals, written plainly. Returns (opti, X, p, beta, nums)."""
    nums = _numbers()
    par, lim, T = nums["par"], nums["limits"], nums["T"]
    h = T / N
    t = np.linspace(0.0, T, N + 1)
    y_f, y_r, dy_f, dy_r = road(t, par)
    M, D = matrices(par)
    Minv = np.linalg.inv(M)

    opti = ca.Opti()
    X = opti.variable(10, N + 1)  # states (q, qd) at the grid points
    p = opti.variable(6)  # k1, c1, k2, c2, k3, c3
    beta = opti.variable()  # peak |zdd1|

    # dynamics xdot = f(x, p, road) as a Function, called at every node
    x_s, p_s, r_s = ca.MX.sym("x", 10), ca.MX.sym("p", 6), ca.MX.sym("r", 4)
    kvec = ca.vertcat(p_s[0], p_s[2], p_s[4], par["k4"], par["k5"])
    cvec = ca.vertcat(p_s[1], p_s[3], p_s[5], par["c4"], par["c5"])
    K = ca.mtimes([D.T, ca.diag(kvec), D])
    C = ca.mtimes([D.T, ca.diag(cvec), D])
    q_s, qd_s = x_s[:5], x_s[5:]
    y = ca.vertcat(0, 0, 0, r_s[0], r_s[1])
    dy = ca.vertcat(0, 0, 0, r_s[2], r_s[3])
    F = ca.mtimes(D.T, kvec * y + cvec * dy)
    qdd_s = ca.mtimes(Minv, F - ca.mtimes(C, qd_s) - ca.mtimes(K, q_s))
    f = ca.Function("f", [x_s, p_s, r_s], [ca.vertcat(qd_s, qdd_s)])

    rk = [ca.DM([y_f[k], y_r[k], dy_f[k], dy_r[k]]) for k in range(N + 1)]
    xdot = [f(X[:, k], p, rk[k]) for k in range(N + 1)]

    opti.minimize(beta)
    opti.subject_to(X[:, 0] == 0)
    for k in range(N):
        opti.subject_to(X[:, k + 1] == X[:, k] + h / 2 * (xdot[k] + xdot[k + 1]))
    limits = np.array(
        [lim["seat_travel"], lim["front_stroke"], lim["rear_stroke"], lim["front_tyre"], lim["rear_tyre"]]
    )
    for k in range(N + 1):
        delta = ca.mtimes(D, X[:5, k]) - ca.DM([0, 0, 0, y_f[k], y_r[k]])
        opti.subject_to(opti.bounded(-limits, delta, limits))
        opti.subject_to(opti.bounded(-beta, xdot[k][5], beta))  # zdd1 = xdot row 5
    W_f = par["g"] * (par["m2"] * par["b"] + par["m1"] * (par["b"] + par["d"])) / (par["a"] + par["b"])
    W_r = par["g"] * (par["m2"] * par["a"] + par["m1"] * (par["a"] - par["d"])) / (par["a"] + par["b"])
    opti.subject_to(par["m1"] * par["g"] / p[0] <= lim["seat_sag"])
    opti.subject_to(W_f / p[2] <= lim["front_sag"])
    opti.subject_to(W_r / p[4] <= lim["rear_sag"])
    opti.subject_to(opti.bounded(nums["lower"], p, nums["upper"]))

    opts = dict(BASELINE_IPOPT)
    opts.update(options or {})
    opti.solver("ipopt", opts)
    return opti, X, p, beta, nums


def solve_baseline(N: int, options: dict | None = None) -> dict:
    """Build, start and solve the baseline at N intervals; times in s."""
    t0, c0 = time.perf_counter(), time.process_time()
    opti, X, p, beta, nums = build_opti(N, options)
    t1 = time.perf_counter()
    X0, beta0 = _simulate_start(nums, N)
    opti.set_initial(X, X0)
    opti.set_initial(p, nums["start"])
    opti.set_initial(beta, beta0)
    t2, c2 = time.perf_counter(), time.process_time()
    try:
        sol = opti.solve()
        stats, ok = sol.stats(), True
        cost, design = float(sol.value(beta)), np.array(sol.value(p)).ravel()
    except RuntimeError:
        stats, ok = opti.stats(), False
        cost, design = float(opti.debug.value(beta)), np.array(opti.debug.value(p)).ravel()
    t3, c3 = time.perf_counter(), time.process_time()
    return {
        "N": N,
        "success": ok and bool(stats.get("success", False)),
        "status": str(stats.get("return_status")),
        "cost": cost,
        "design": dict(zip(nums["names"], design.tolist())),
        "iterations": int(stats.get("iter_count", 0)),
        "build_time_s": (t1 - t0) + (t2 - t1),
        "model_build_s": t1 - t0,
        "start_s": t2 - t1,
        "solve_time_s": t3 - t2,
        "total_s": t3 - t0,
        "build_cpu_s": c2 - c0,
        "solve_cpu_s": c3 - c2,
        "n_variables": int(opti.nx),
        "n_constraints": int(opti.ng),
        "ipopt_timing": {
            k: float(v) for k, v in stats.items() if k.startswith(("t_proc_", "t_wall_")) or k == "iter_count"
        },
        "n_calls": {k: int(v) for k, v in stats.items() if k.startswith("n_call_")},
    }


def library_tr(N: int) -> dict:
    """The library's TR optimum at N intervals (CasADi, IPOPT defaults of the library)."""
    from dynopt_lite.api import solve

    sol = solve(suspension_problem(), "tr", N + 1, "casadi")
    return {
        "cost": float(sol.cost),
        "design": dict(sol.design),
        "success": bool(sol.success),
        "iterations": sol.stats["iterations"],
    }


def relative_difference(baseline: dict, library: dict) -> float:
    """Largest relative difference of cost and design between two optima."""
    diffs = [abs(baseline["cost"] - library["cost"]) / abs(library["cost"])]
    diffs += [abs(baseline["design"][k] - v) / abs(v) for k, v in library["design"].items()]
    return float(max(diffs))


def check_against_library(
    N: int, tolerance: float = 1e-6, baseline: dict | None = None, library: dict | None = None
) -> float:
    """Assert the baseline reaches the library's TR optimum within ``tolerance`` (relative)."""
    baseline = solve_baseline(N) if baseline is None else baseline
    library = library_tr(N) if library is None else library
    if not (baseline["success"] and library["success"]):
        raise AssertionError(f"N = {N}: baseline {baseline['status']}, library success {library['success']}")
    diff = relative_difference(baseline, library)
    if diff > tolerance:
        raise AssertionError(f"N = {N}: baseline and library optima differ by {diff:.3g} (relative) > {tolerance:g}")
    return diff


# ------------------------------------------------------------------------------------------------
# the comparison study: library TR against this baseline, interleaved, in fresh processes
# ------------------------------------------------------------------------------------------------
#: options pinned for the library-versus-baseline comparison, applied to BOTH sides: IPOPT relaxes
#: every bound by bound_relax_factor (1e-8) in the units the solver sees; the library's scaled units
#: and the baseline's unscaled ones relax the suspension's limits by different amounts (README,
#: "Library TR against the plain Opti baseline"), so with 0 both solve the same constraints.
COMPARISON_OPTIONS = {"ipopt.bound_relax_factor": 0.0}


def _baseline_run(spec) -> dict:
    r = solve_baseline(spec["N"], spec.get("options", {}))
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


def worker(spec) -> dict:
    """One measurement: the baseline, or the library's TR through ``formulations.library_solve``."""
    if spec["kind"] == "baseline":
        return _baseline_run(spec)
    from formulations import library_solve

    return library_solve(spec)


def compare(nodes, repeats, store, timeout) -> None:
    """Library TR and the baseline at each N, repeats interleaved, the same pinned options."""
    for N in nodes:
        for i in range(repeats):
            for kind in ("library", "baseline"):
                s = {"kind": kind, "N": N, "options": COMPARISON_OPTIONS, "repeat": i, "role": "comparison"}
                if kind == "library":
                    s.update({"formulation": "tr", "backend": "casadi", "solver": "ipopt"})
                store.run(__file__, s, timeout)


def report(results: dict, meta: dict | None = None) -> str:
    fmt, per_iteration = common.fmt, common.per_iteration
    g = common.grouped(results)
    comp = {}
    for k, r in g.items():
        if k[6] == "comparison":
            comp.setdefault(k[4], {})[k[0]] = r
    lines = common.machine_line(meta)
    lines.append(
        "### Library TR (CasADi/IPOPT) versus the plain Opti baseline "
        f"(both with {COMPARISON_OPTIONS}; median of the repeats; ratios = baseline / library)"
    )
    lines.append("")
    header = (
        "N | library iter | library build s | library solve s | library total s | baseline iter "
        "| baseline build s | baseline solve s | baseline total s | total ratio | total ratio (CPU) "
        "| solve ratio | per-iteration ratio (wall / CPU) | optimum rel. diff"
    ).split(" | ")
    rows = []
    for N in sorted(comp):
        L, B = comp[N].get("library"), comp[N].get("baseline")
        if not L or not B or "solve_s" not in L or "solve_s" not in B:
            rows.append([N, " / ".join(f"{k} {v.get('status')}" for k, v in comp[N].items())] + [""] * 12)
            continue
        lt, bt = L["build_s"] + L["solve_s"], B["build_s"] + B["solve_s"]
        lc, bc = L["build_cpu_s"] + L["solve_cpu_s"], B["build_cpu_s"] + B["solve_cpu_s"]
        diff = relative_difference(B, L) if L.get("success") and B.get("success") else None

        def pi(cpu, B=B, L=L):
            b, l_ = per_iteration(B, cpu), per_iteration(L, cpu)
            return b / l_ if b and l_ else None

        rows.append(
            [N, L["iterations"], fmt(L["build_s"]), fmt(L["solve_s"]), fmt(lt), B["iterations"]]
            + [fmt(B["build_s"]), fmt(B["solve_s"]), fmt(bt), fmt(bt / lt, ".2f"), fmt(bc / lc, ".2f")]
            + [fmt(B["solve_s"] / L["solve_s"], ".2f"), f"{fmt(pi(False), '.2f')} / {fmt(pi(True), '.2f')}"]
            + [fmt(diff, ".1e")]
        )
    lines += [common.markdown_table(header, rows), ""]
    L, B = comp.get(800, {}).get("library"), comp.get(800, {}).get("baseline")
    if L and B and "solve_s" in L and "solve_s" in B:  # the target is stated at N = 800
        ratio = (B["build_s"] + B["solve_s"]) / (L["build_s"] + L["solve_s"])
        ratio_cpu = (B["build_cpu_s"] + B["solve_cpu_s"]) / (L["build_cpu_s"] + L["solve_cpu_s"])
        lines += ["### Targets", ""]
        lines.append(
            f"* TR at N = 800, plain Opti baseline / library (build + solve): {ratio:.2f}x wall, "
            f"{ratio_cpu:.2f}x CPU -> {'MET' if min(ratio, ratio_cpu) >= 2 else 'NOT MET'} (target >= 2x)"
        )
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", default="200", help="number of intervals N (comma-separated with --compare)")
    parser.add_argument(
        "--compare",
        action="store_true",
        help="the comparison study: library TR and the baseline in fresh processes, interleaved repeats",
    )
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats of each side (median)")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per solve")
    common.add_results_arguments(parser, "print the comparison tables of a results JSON and exit")
    args = parser.parse_args(argv)
    if common.worker_or_report(args, worker, report):
        return
    print(common.stamp(), flush=True)
    if args.compare:
        store = common.ResultsFile(args.out, args.resume)
        compare([int(n) for n in args.nodes.split(",") if n], args.repeats, store, args.timeout)
        print(report(store.results, store.meta))
        return
    N = int(args.nodes)
    base = solve_baseline(N)
    lib = library_tr(N)
    print({k: base[k] for k in ("status", "cost", "iterations", "model_build_s", "start_s", "solve_time_s")})
    print("library", lib)
    print(f"relative difference {relative_difference(base, lib):.3g}")


if __name__ == "__main__":
    main()
