"""SLSQP with and without the library's BLAS-thread limit (benchmarks/README.md, "BLAS threads").

SciPy's SLSQP works on dense matrices of a few hundred to a thousand rows, where OpenBLAS threads
cost more than they give, and much more once the threads outnumber the free cores. This script
solves the short suspension (0.6 s) with HS on 49 points by SLSQP, each solve in a fresh process,
with ``blas_threads=1`` (the library's default for SLSQP) and ``blas_threads=None`` (OpenBLAS's own
count, here the environment's), once alone and once as two processes at the same time (what
``pytest -n 2`` does), and prints the wall time of each solve, its cost and its status.

Usage (from the repository root)::

    PYTHONPATH=. python benchmarks/blas_threads.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import common

SOLVE = """
import json, sys, time, warnings
warnings.simplefilter("ignore")
import dynopt_lite as dl
from dynopt_lite.examples.suspension import suspension_problem
threads = None if sys.argv[1] == "none" else int(sys.argv[1])
problem = suspension_problem(horizon=0.6)
start = time.perf_counter()
s = dl.solve(problem, "hs", 49, "scipy", solver="slsqp", blas_threads=threads)
print(json.dumps({"seconds": time.perf_counter() - start, "cost": s.cost, "status": s.status}))
"""


def run(threads: str, copies: int) -> list[dict]:
    """``copies`` fresh processes solving at the same time, each with the limit ``threads``."""
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    procs = [
        subprocess.Popen([sys.executable, "-c", SOLVE, threads], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(copies)
    ]
    return [json.loads(p.communicate()[0]) for p in procs]


def main() -> None:
    print(common.stamp())  # the threads are this study's subject: the environment is passed on as it is
    load = os.getloadavg()[0]
    blas = os.environ.get("OPENBLAS_NUM_THREADS")
    print(f"load average {load:.1f}, {os.cpu_count()} cores, OPENBLAS_NUM_THREADS={blas}")
    print("| blas_threads | processes at once | wall time per solve (s) | cost | status |")
    print("|---|---|---|---|---|")
    times = {}
    for copies in (1, 2):
        for threads in ("1", "none"):
            results = run(threads, copies)
            times[threads, copies] = max(r["seconds"] for r in results)
            seconds = ", ".join(f"{r['seconds']:.1f}" for r in results)
            costs = {f"{r['cost']:.10f}" for r in results}
            print(f"| {threads} | {copies} | {seconds} | {', '.join(sorted(costs))} | {results[0]['status']} |")
    for copies in (1, 2):
        print(f"{copies} process(es): unlimited / one thread = {times['none', copies] / times['1', copies]:.1f}x")


if __name__ == "__main__":
    main()
