"""Parameter studies on Dask (issue 24): three measurements, printed as Markdown tables.

1. The suspension's Pareto front (8 values of the suspension-stroke limit, HS, 201 nodes: the coarsest of
   101, 121, 161 and 201 points on which every point's re-simulation verifies, as in tests/harness/test_sweep.py) on a
   LocalCluster of 2 workers against 1 worker: wall time of the same study.
2. Continuation against independent cold starts along the gait's speed (0.8 to 1.6 m/s, 9 points,
   HS at the default grid, no re-simulation): total iterations, and the largest cost difference where
   both reach the same optimum (costs within 1e-4 relative are taken as the same optimum).
3. A multi-start on the gait (HS, 16 seeded random starts): the distinct optima, their admissibility,
   and the best admissible optimum against the default start's.

    PYTHONPATH=. nice python benchmarks/sweep.py [--quick] > /tmp/sweep_tables.md

The machine's load (``uptime``) is printed with the tables: the ratio of part 1 only means something on
an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import time

import common
import numpy as np

from dynopt_lite.studies import open_client, sweep


def workers_speedup(limits, nodes):
    times = {}
    for workers in (1, 2):
        with open_client(workers=workers) as client:
            client.wait_for_workers(workers)
            start = time.perf_counter()
            result = sweep("suspension", {"suspension_stroke": limits}, formulations="hs", nodes=nodes, client=client)
            times[workers] = (time.perf_counter() - start, result)
    ok = all(r["success"] for r in times[2][1].rows)
    print("| workers | wall time (s) | points succeeded |")
    print("|---|---|---|")
    for workers, (seconds, result) in times.items():
        print(f"| {workers} | {seconds:.1f} | {sum(r['success'] for r in result.rows)}/{len(result.rows)} |")
    print(f"\nratio 1 worker / 2 workers: {times[1][0] / times[2][0]:.2f} (every point succeeded: {ok})\n")
    print(
        "| stroke limit (m) | J* (m/s^2) | dJ*/d limit, multipliers | central difference | same active set | verified |"
    )
    print("|---|---|---|---|---|---|")
    for entry, row in zip(
        times[2][1].front("suspension_stroke"),
        sorted(times[2][1].rows, key=lambda r: r["parameters"]["suspension_stroke"]),
    ):
        fmt = lambda v: "-" if v is None else f"{v:.4g}"
        print(
            f"| {entry['value']:.4g} | {fmt(entry['cost'])} | {fmt(entry['slope'])} "
            f"| {fmt(entry['central_difference'])} | {entry['same_active_set']} | {row['verified']} |"
        )


def continuation_against_cold(speeds, client):
    chained = sweep("gait", {"speed": speeds}, formulations="hs", continuation="speed", client=client, verify=False)
    cold = sweep("gait", {"speed": speeds}, formulations="hs", client=client, verify=False)
    print("| speed (m/s) | J* continuation | iterations | start | J* cold | iterations | same optimum |")
    print("|---|---|---|---|---|---|---|")
    worst, totals = 0.0, [0, 0]
    for a, b in zip(chained.rows, cold.rows):
        same = a["success"] and b["success"] and abs(a["cost"] - b["cost"]) <= 1e-4 * abs(b["cost"])
        if same:
            worst = max(worst, abs(a["cost"] - b["cost"]) / abs(b["cost"]))
        totals[0] += a["iterations"] or 0
        totals[1] += b["iterations"] or 0
        fmt = lambda v: "-" if v is None else f"{v:.7g}"
        print(
            f"| {a['parameters']['speed']:.2f} | {fmt(a['cost'])} | {a['iterations']} | {a['warm_start']} "
            f"| {fmt(b['cost'])} | {b['iterations']} | {same} |"
        )
    print(
        f"\ntotal iterations: continuation {totals[0]}, independent cold starts {totals[1]}; largest relative "
        f"cost difference where the optimum is the same: {worst:.2g}\n"
    )


def multistart(starts, client, spread=0.2):
    result = sweep("gait", {}, formulations="hs", starts=starts, seed=0, spread=spread, client=client)
    default = next(r for r in result.rows if r["start"]["index"] == 0)
    optima = result.optima()
    print("| J* (N^2 m^2 s) | starts that reach it | admissible |")
    print("|---|---|---|")
    for optimum in optima:
        print(f"| {optimum['cost']:.7g} | {optimum['starts']} | {optimum['admissible']} |")
    admissible = [r for r in result.rows if r["success"] and (r.get("verification") or {}).get("admissible")]
    best = min(admissible, key=lambda r: r["cost"]) if admissible else None
    failed = sum(not r["success"] for r in result.rows)
    print(
        f"\n{len(optima)} distinct optima from {starts} starts ({failed} failed); default start: "
        f"J* = {default['cost']:.7g} (admissible: {(default.get('verification') or {}).get('admissible')}); best "
        f"admissible: "
        + ("none" if best is None else f"J* = {best['cost']:.7g} from start {best['start']['index']}")
        + f"; best admissible <= default: {best is not None and best['cost'] <= default['cost'] + 1e-9}\n"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer points (a smoke run)")
    parser.add_argument("--parts", default="1,2,3")
    parser.add_argument("--spread", type=float, default=0.2, help="size of the multi-start's perturbations, rad")
    args = parser.parse_args()
    parts = set(args.parts.split(","))
    print(f"{common.stamp()}\n")
    if "1" in parts:
        limits = [float(v) for v in np.linspace(0.046, 0.053, 4 if args.quick else 8)]
        print("### 2 workers against 1 worker: the suspension's Pareto front\n")
        workers_speedup(limits, 201)
    with open_client(workers=2) as client:
        if "2" in parts:
            print("### Continuation against independent cold starts along the gait's speed\n")
            continuation_against_cold([float(v) for v in np.linspace(0.8, 1.6, 3 if args.quick else 9)], client)
        if "3" in parts:
            print(f"### Multi-start on the gait (spread {args.spread:g} rad)\n")
            multistart(4 if args.quick else 16, client, args.spread)
    print(f"Finished at {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {common.load_average()}")


if __name__ == "__main__":
    main()
