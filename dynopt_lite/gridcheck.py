"""Checks of a grid before a formulation is built on it: memory and resolution.

Memory. The symbolic build is what grows with the grid: the NLP traced as a CasADi SX graph (with its
Jacobian and Lagrangian Hessian; for the conventional formulation on CasADi, the Newmark recursion)
and the solver's matrices. Its size is estimated as the registry entry's ``memory_per_grid_scalar``
(bytes, per backend) times the number of scalar variables plus constraint rows of the build on
``nodes`` grid points, which the entry extrapolates linearly from two builds on a handful of points
(``grid_size``), so nothing of the size of the grid is allocated. Each factor was measured by
``benchmarks/grid_memory.py``: the growth of the peak resident memory (``resource.getrusage``) of a
solve stopped after one iteration on grids of 1001 and 3001 points (or 2001 and 6001), on the 5-DOF
suspension (benchmarks/README.md has the numbers): the growth of the peak memory between the grids
over the growth of the grid size, or where the growth is faster than linear (the SciPy path of the
simultaneous formulations) the ratio on the smaller grid; a family of formulations uses the
smallest of its ratios, so the estimate errs on the low side and refuses only grids that certainly
do not fit. Available memory is read from ``/proc/meminfo``
(``MemAvailable``), else from ``os.sysconf``.

Resolution. The model is linearized at its initial state and starting design (mass matrix
M = dR/dqdd and stiffness K = dR/dq of the one residual, by CasADi), and its highest natural
frequency omega_max is the square root of the largest positive generalized eigenvalue of (K, M). A
grid with h omega_max above the formulation's ``resolution_limit`` (a documented constant of each
registry entry: four grid points per period of the fastest mode, pi / 2, for most; see each module)
gets a UserWarning naming the mode and the node count that resolves it, attributed to the first line
of the caller's code outside the package (:func:`dynopt_lite.callers.outside_stacklevel`).
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.linalg

from . import xp
from .callers import outside_stacklevel
from .validation import check_nodes, node_times


def available_memory() -> float:
    """Memory available to a new allocation, bytes (``MemAvailable``; else free physical pages)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def estimated_memory(problem, entry, nodes: int, options=None, backend: str | None = None) -> float:
    """Estimated bytes of building formulation ``entry`` on ``nodes`` grid points and solving it on
    ``backend`` (None: the traced NLP alone, as the CasADi path traces it, for
    :func:`dynopt_lite.api.transcribe` and :func:`dynopt_lite.api.simulate_formulation`)."""
    factor = entry.memory_per_grid_scalar[backend or "casadi"]
    return factor * entry.grid_size(problem, nodes, **dict(options or {}))


def check_memory(problem, entry, nodes: int, options=None, backend: str | None = None) -> None:
    """Raise a ValueError naming ``nodes`` when the grid's estimated memory exceeds what is available."""
    estimate, available = estimated_memory(problem, entry, nodes, options, backend), available_memory()
    path = f" ({backend} backend)" if backend else ""
    if estimate > available:
        largest = int(nodes * available / estimate)
        raise ValueError(
            f"nodes = {nodes} needs an estimated {estimate / 1e9:.3g} GB for formulation "
            f"{entry.name!r} on problem {problem.name!r}{path}, more than the {available / 1e9:.3g} GB "
            f"this machine has available; the largest node count that fits is about {largest}"
        )


def fastest_mode(problem):
    """``(omega_max, dof)`` of the model linearized at the initial state and starting design:
    rad/s, and the index of the largest entry of its eigenvector; None without a positive mode."""
    model, n = problem.model, problem.model.n
    if n == 0:
        return None
    if problem.initial_state is not None:
        q0, qd0 = (np.asarray(v, dtype=float).reshape(n, 1) for v in problem.initial_state[:2])
    else:
        q0 = qd0 = np.zeros((n, 1))
    x0 = problem.initial_states if problem.initial_states is not None else np.zeros(model.nx)
    x0 = x0.reshape(-1, 1) if model.nx else None
    p = problem.parameters(problem.design_start())
    u0 = np.asarray(problem.force_start, dtype=float).reshape(-1, 1) if model.nu else None
    t0 = np.zeros(1)
    qdd0 = np.real(np.asarray(model.solve_accelerations(t0, q0, qd0, u0, p, x0), dtype=float)).reshape(n, 1)
    q, qd, qdd = (ca.SX.sym(name, n, 1) for name in ("q", "qd", "qdd"))
    u_sym = xp.constant(u0, q) if u0 is not None else None
    residual = model.equations(t0, q, qd, qdd, u_sym, p, xp.constant(x0, q) if x0 is not None else None)
    linear = ca.Function("linearized", [q, qd, qdd], [ca.jacobian(residual, qdd), ca.jacobian(residual, q)])
    M, K = (np.array(value) for value in linear(q0, qd0, qdd0))
    with np.errstate(all="ignore"):
        eigenvalues, vectors = scipy.linalg.eig(K, M)
    real = np.isfinite(eigenvalues) & (np.abs(np.imag(eigenvalues)) <= 1e-9 * np.abs(eigenvalues))
    positive = np.flatnonzero(real & (np.real(eigenvalues) > 0))
    if positive.size == 0:
        return None
    k = positive[np.argmax(np.real(eigenvalues[positive]))]
    return float(np.sqrt(np.real(eigenvalues[k]))), int(np.argmax(np.abs(vectors[:, k])))


def check_resolution(problem, entry, nodes) -> None:
    """Warn (UserWarning) when h omega_max exceeds the formulation's ``resolution_limit``, h the
    widest interval of the grid ``nodes`` (a count or the node times)."""
    mode = fastest_mode(problem)
    if mode is None:
        return
    omega, dof = mode
    uniform = np.ndim(nodes) == 0
    if problem.free_horizon is None:
        h = float(np.max(np.diff(node_times(nodes, problem.horizon))))
    else:  # fractions of T: the widths at the horizon's start
        h = problem.horizon * float(np.max(np.diff(node_times(nodes, 1.0))))
    limit = entry.resolution_limit
    if h * omega <= limit:
        return
    names = problem.model.coordinate_names
    where = f", mostly in {names[dof]!r}" if dof < len(names) else ""
    if uniform:
        grid, remedy = f"nodes = {nodes}", f"at least {math.ceil(problem.horizon * omega / limit) + 1} nodes resolve it"
    else:
        grid = f"the grid of {check_nodes(nodes)} nodes (widest interval {h:.3g} s)"
        remedy = f"intervals of at most {limit / omega:.3g} s resolve it"
    warnings.warn(
        f"{grid} is too coarse for the fastest mode of model {problem.model.name!r}: "
        f"omega = {omega:.4g} rad/s ({omega / (2 * math.pi):.4g} Hz){where}, so h omega = "
        f"{h * omega:.3g} exceeds formulation {entry.name!r}'s resolution limit {limit:.3g}; "
        f"{remedy}",
        UserWarning,
        stacklevel=outside_stacklevel(),
    )


def check_grid(problem, entry, nodes: int, options=None, backend: str | None = None) -> None:
    """:func:`check_memory` and :func:`check_resolution` for a build of ``entry`` on ``nodes`` points
    to be solved on ``backend`` (None: built and traced, not solved)."""
    count = check_nodes(nodes)
    check_memory(problem, entry, count, options, backend)
    check_resolution(problem, entry, nodes)
