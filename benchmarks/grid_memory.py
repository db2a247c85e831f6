"""Measure the memory a grid costs: the factor ``dynopt_lite.gridcheck.BYTES_PER_GRID_SCALAR``.

For each formulation and grid, a fresh process builds and solves the suspension problem with one
solver iteration (IPOPT on the CasADi path, the default SciPy solver on the SciPy path) and reports the
growth of its peak resident memory
(``resource.getrusage``) over the memory after the imports, with the grid size the registry entry
estimates (scalar variables plus constraint rows). The factor is the growth between two grids
divided by the growth of the grid size.

    python benchmarks/grid_memory.py [--formulations tr,hs,cd] [--nodes 2001,8001] [--backend casadi]
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys

import common

CHILD = """
import json, resource, sys, warnings
warnings.simplefilter("ignore")
import dynopt_lite as dl
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.formulations import formulation_entry
formulation, nodes, backend = sys.argv[1], int(sys.argv[2]), sys.argv[3]
problem = suspension_problem()
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
dl.solve(problem, formulation, nodes, backend, **({"ipopt.max_iter": 1} if backend == "casadi" else {"maxiter": 1}))
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
size = formulation_entry(formulation).grid_size(problem, nodes)
print(json.dumps({"formulation": formulation, "nodes": nodes, "bytes": after - before, "size": size}))
"""


def measure(formulation: str, nodes: int, backend: str) -> dict:
    command = [sys.executable, "-c", CHILD, formulation, str(nodes), backend]
    out = common.run_command(command, None)
    if out.returncode != 0:
        raise subprocess.CalledProcessError(out.returncode, command, out.stdout, out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulations", default="tr,hs,cd")
    parser.add_argument("--nodes", default="2001,8001")
    parser.add_argument("--backend", default="casadi", choices=("casadi", "scipy"))
    args = parser.parse_args(argv)
    grids = [int(n) for n in args.nodes.split(",")]
    print(common.stamp(), flush=True)
    for formulation in args.formulations.split(","):
        records = [measure(formulation, n, args.backend) for n in grids]
        for r in records:
            print(
                f"{formulation:8s} {args.backend:6s} nodes {r['nodes']:7d}  size {r['size']:10.0f}  peak growth "
                f"{r['bytes'] / 1e6:9.1f} MB  ({r['bytes'] / r['size']:.0f} B per scalar)"
            )
        for a, b in itertools.pairwise(records):
            print(
                f"{formulation:8s} {args.backend:6s} factor {a['nodes']} -> {b['nodes']}: "
                f"{(b['bytes'] - a['bytes']) / (b['size'] - a['size']):.0f} B per scalar"
            )


if __name__ == "__main__":
    main()
