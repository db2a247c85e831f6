"""The conventional formulation's gradients on the suspension: direct differentiation against the adjoint.

The suspension's min-max problem has m = 1 + n_g functions (the cost and every point-wise constraint
row); the adjoint method needs one backward sweep per function, direct differentiation one forward
sweep per design variable. This study times
:func:`dynopt_lite.formulations.conventional.design_gradients` (values and gradients of all m
functions, one Newmark simulation; its own ``time_s``) with nb = 1 to 16 design variables at N =
``--gradient-n`` intervals, and with the suspension's six design variables at each N of
``--gradient-nodes``, and the peak memory each method adds (benchmarks/README.md, "The conventional
formulation's gradients: direct against adjoint").

Every measurement runs in a fresh subprocess with one BLAS thread (:func:`common.run_worker`); the
memory is that process's peak RSS over the RSS after the imports.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/gradients.py --quick             # nb = 1, 6, 16 at N = 100
    PYTHONPATH=. python benchmarks/gradients.py                     # the README's table
    PYTHONPATH=. python benchmarks/gradients.py --out benchmarks/results.json --resume
    PYTHONPATH=. python benchmarks/gradients.py --report benchmarks/results.json
"""

from __future__ import annotations

import argparse
import sys

import common

#: design variables added in this order (the suspension's six keep their bounds)
GRADIENT_PARAMETERS = ("k1", "c1", "k2", "c2", "k3", "c3", "k4", "k5", "c4", "c5", "m1", "m2", "I", "m4", "m5", "d")
GRADIENT_NB = (1, 2, 4, 6, 8, 12, 16)
METHODS = ("direct", "adjoint")


def design_variables(problem, nb):
    """The first nb of GRADIENT_PARAMETERS as design variables (the suspension's six keep their bounds)."""
    from dynopt_lite.problem import DesignVariable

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


def gradients(spec) -> dict:
    from dynopt_lite.examples.suspension import suspension_problem
    from dynopt_lite.formulations.conventional import design_gradients

    problem = suspension_problem()
    problem = problem.replace(design=design_variables(problem, spec["nb"]))
    result = design_gradients(problem, nodes=spec["N"] + 1, method=spec["method"])
    return {
        "status": "ok",
        "success": True,
        "time_s": float(result.time_s),
        "simulations": int(result.simulations),
        "n_functions": int(1 + result.constraints.size),
        "nz": int(result.z.size),
    }


def plan(n: int, nbs: list[int], nodes: list[int]) -> list[dict]:
    specs = [{"kind": "gradients", "method": m, "N": n, "nb": nb} for nb in nbs for m in METHODS]
    specs += [{"kind": "gradients", "method": m, "N": N, "nb": 6} for N in nodes if N != n for m in METHODS]
    return specs


def report(results: dict, meta: dict | None = None) -> str:
    fmt = common.fmt
    grads = {k: r for k, r in common.grouped(results).items() if k[0] == "gradients"}
    lines = common.machine_line(meta)
    lines.append(
        "### Conventional formulation: gradient cost, direct versus adjoint (values and gradients of "
        "all m = 1 + n_g functions, one Newmark simulation)"
    )
    lines.append("")
    header = "N | nb | functions m | direct s | adjoint s | adjoint / direct | direct +MB | adjoint +MB".split(" | ")
    rows = []
    for N, nb in sorted({(k[4], k[5]) for k in grads}):
        d = grads.get(("gradients", "", "", "direct", N, nb, "")) or {}
        a = grads.get(("gradients", "", "", "adjoint", N, nb, "")) or {}
        dt, at = d.get("time_s"), a.get("time_s")
        m = (d or a).get("n_functions")
        rows.append(
            [N, nb, m if m else "-", fmt(dt) if dt else d.get("status", "-"), fmt(at) if at else a.get("status", "-")]
            + [fmt(at / dt if at and dt else None, ".1f"), fmt(d.get("delta_mb"), ".0f"), fmt(a.get("delta_mb"), ".0f")]
        )
    lines += [common.markdown_table(header, rows), ""]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gradient-n", type=int, default=200, help="N of the direct/adjoint study over nb")
    parser.add_argument("--gradient-nb", default=",".join(map(str, GRADIENT_NB)))
    parser.add_argument("--gradient-nodes", default="100,200,400,800", help="N of the direct/adjoint study at nb = 6")
    parser.add_argument("--quick", action="store_true", help="smoke run: nb = 1, 6, 16 at N = 100")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per measurement")
    common.add_results_arguments(parser, "print the table of a results JSON and exit")
    args = parser.parse_args(argv)
    if common.worker_or_report(args, gradients, report):
        return
    if args.quick:
        args.gradient_nb, args.gradient_nodes, args.gradient_n = "1,6,16", "100", 100
    print(common.stamp(), flush=True)
    store = common.ResultsFile(args.out, args.resume)
    nbs = [int(x) for x in str(args.gradient_nb).split(",") if x]
    nodes = [int(x) for x in str(args.gradient_nodes).split(",") if x]
    for spec in plan(args.gradient_n, nbs, nodes):
        store.run(__file__, spec, args.timeout)
    print()
    print(report(store.results, store.meta))


if __name__ == "__main__":
    sys.exit(main())
