"""Conventional (nested) formulation: only the design is optimized (Wang & Arora, Section 4).

Section 4.1: the state is an implicit function of the design b. Every evaluation integrates the
equations of motion (Eq. 2.1.2) by Newmark's method (:mod:`dynopt_lite.sensitivity`, relations
(N1)-(N3); average acceleration beta = 1/4, gamma = 1/2 by default) on the uniform grid of ``nodes``
points, and the problem's functions are evaluated at the grid points exactly as in the simultaneous
formulations (:class:`~dynopt_lite.formulations.base.Transcription` is reused for that):

    find      b (nb), and beta (1, only with a peak cost; not Newmark's beta)
    minimize  psi_0 = integral (trapezoidal at the nodes) + terminal + beta
    subject   boundary conditions on the integrated end states (the fixed initial state is not a
              constraint: the integration imposes it), design constraints (Eq. 2.2.2), point-wise
              constraints at every grid point (Eq. 2.2.3-2.2.8), -beta <= r(t_j) <= beta (min-max)

Section 4.2: gradients of every function by design sensitivity analysis of the discrete Newmark
recursion, ``gradient="direct"`` (one recursion per design variable) or ``"adjoint"`` (one per
function); ``"auto"`` (default) picks the one with fewer recursions. Point-wise constraints make the
number of functions m = 1 + n_g grow with the grid, so "auto" means "direct" unless nb > m.

Decision vector z: design b (nb) | beta (1, with a peak cost; ``stats["peak_index"] = nb``).
The constraint Jacobian dg/dz is dense (n_g x nz; ``stats["jac_nnz"]`` counts all its entries).
Constraint vector g: as in formulations/base.py without the formulation defects (and without the
initial-state group). Forces u, if the model has any, stay fixed at ``problem.force_start``: the
report's conventional formulation optimizes design variables only (Section 2.1).

Backends
--------
* ``"scipy"``: SLSQP (dense SQP, suits the few variables here; the recommended SciPy solver) or
  trust-constr with BFGS Hessian approximations, both with the DSA gradients and the dense Jacobian.
  trust-constr's interior point stops on its ``gtol`` test while the barrier parameter is still large
  (with SciPy's defaults the isolator's cost came out 6e-4 too high after 212 iterations), so here the
  barrier starts at 1e-8 (``initial_barrier_parameter``, ``initial_barrier_tolerance``; override as
  options): 11 iterations, cost within 1e-6 of SLSQP's.
* ``"casadi"``: the same recursion is built symbolically and IPOPT (or sqpmethod) gets exact first and
  second derivatives by algorithmic differentiation. Each step's equation (N3) is solved by a fixed
  number of Newton steps from qdd_k (``newton_steps``): for models whose residual is affine in
  (q, qd, qdd) one step is exact, and ``"auto"`` uses 1; otherwise ``"auto"`` uses 4 and AD
  differentiates the truncated iteration (its derivatives converge with it). The reported
  trajectories and values are always those of the converged numeric Newmark response.
  ``sqpmethod`` uses the QP solver ipqp here (see :data:`SQP_QP_DEFAULTS`).

Both backends work in variables scaled like :mod:`dynopt_lite.nlp` (design by its bound magnitude,
rows by the largest entry of the scaled Jacobian at the start, cost by its largest gradient entry).
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.optimize import BFGS, Bounds, NonlinearConstraint

from .. import xp
from ..derivatives import ComplexStepJacobian
from ..feasibility import FEASIBILITY_TOLERANCE, grid_violations, is_feasible, verdict
from ..problem import Problem
from ..results import Solution
from ..sensitivity import (NewmarkConvergenceError, NewmarkResponse, adjoint_gradients,
                           direct_sensitivities, integrate_newmark, newmark_update, residual_partials)
from ..solvers import SOLVERS, RawResult
from ..solvers.scipy_backend import _slsqp_status, minimize_within
from ..validation import check_choice, check_finite_scalar, check_nodes
from .base import Transcription
from .interpolation import cubic_hermite

GRADIENT_METHODS = ("auto", "direct", "adjoint")
#: sqpmethod's QP solver here: the QP is dense (nz variables, every grid-point row) and qrqp's active
#: set took 1.5 s per QP on the isolator (nz = 3, 303 rows); CasADi's interior-point ipqp takes ms
SQP_QP_DEFAULTS = {"qpsol": "ipqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                      "print_info": False, "error_on_fail": False}}
FD_STEP = 1e-6


class NodalFunctions(Transcription):
    """The problem's functions of nodal values w = (q, qd, qdd, b, beta): the shared machinery of
    :class:`Transcription` with no trajectory variables of its own and no defects.

    Layout of w (blocks, each flattened column by column): q (n, K) | qd (n, K) | qdd (n, K) |
    design (nb) | peak (1, with a peak cost). Forces: fixed at ``problem.force_start``.
    """

    name = "conventional"
    order = 2

    def declare(self):
        for name in ("q", "qd", "qdd"):
            self.layout.add(name, self.n, self.nodes)

    def fixed_forces(self):
        return np.tile(self.problem.force_start[:, None], (1, self.nodes)) if self.nu else None

    def node_values(self, w, p):
        u = self.fixed_forces()
        q = self.layout.view(w, "q")
        return (q, self.layout.view(w, "qd"), self.layout.view(w, "qdd"),
                xp.constant(u, q) if u is not None else None)

    def defects(self, w, p):
        return []


class Conventional:
    """The nested problem on a grid: values and gradients of the cost and constraints in z = (b, beta).

    Parameters
    ----------
    problem : Problem
        Needs ``initial_state`` and at least one design variable (for solving; ``nb = 0`` still
        simulates).
    nodes : int
        Grid points N + 1.
    beta, gamma : float
        Newmark parameters (0 <= beta <= 1/2, 0 <= gamma <= 1).
    newton_tol, newton_max_iter : float, int
        Newton's method on each step (see :func:`~dynopt_lite.sensitivity.integrate_newmark`).
    """

    def __init__(self, problem: Problem, nodes: int, beta: float = 0.25, gamma: float = 0.5,
                 newton_tol: float = 1e-12, newton_max_iter: int = 25):
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
        if problem.initial_state is None:
            raise ValueError(f"the conventional formulation integrates from problem.initial_state, but "
                             f"problem {problem.name!r} has none; give initial_state=(q0, qd0)")
        self.beta = check_finite_scalar("beta (Newmark)", beta, nonnegative=True)
        self.gamma = check_finite_scalar("gamma (Newmark)", gamma, nonnegative=True)
        if self.beta > 0.5 or self.gamma > 1.0:
            raise ValueError(f"Newmark parameters must satisfy 0 <= beta <= 1/2 and 0 <= gamma <= 1; "
                             f"got beta = {beta}, gamma = {gamma}")
        self.newton_tol = check_finite_scalar("newton_tol", newton_tol, positive=True)
        self.newton_max_iter = int(check_finite_scalar("newton_max_iter", newton_max_iter, positive=True))
        self.problem = problem
        # the functions: the problem without its initial-state group (the integration imposes it)
        self.functions = NodalFunctions(problem.replace(initial_state=None), check_nodes(nodes))
        f = self.functions
        self.t, self.h, self.nodes, self.n, self.nb = f.t, f.h, f.nodes, f.n, f.nb
        self.has_peak = f.has_peak
        self.nz = self.nb + int(self.has_peak)
        self.lbz = np.concatenate([f.layout.blocks["design"].lower, [0.0] * self.has_peak])
        self.ubz = np.concatenate([f.layout.blocks["design"].upper, [np.inf] * self.has_peak])
        self.lbg, self.ubg = f.constraint_bounds()
        self.n_g = self.lbg.size
        self._w_jacobian = None
        self._cache = {}
        self.counts = {"simulations": 0, "gradients": 0}

    # -- z <-> w -------------------------------------------------------------------------------
    def response(self, design) -> NewmarkResponse:
        """Newmark response (N1)-(N3) at the design (array nb)."""
        self.counts["simulations"] += 1
        q0, qd0 = self.problem.initial_state
        return integrate_newmark(self.problem.model, self.t, q0, qd0, self.functions.fixed_forces(),
                                 self.problem.parameters(np.asarray(design, dtype=float)),
                                 self.beta, self.gamma, self.newton_tol, self.newton_max_iter)

    def _w(self, response, z):
        layout = self.functions.layout
        values = {"q": response.q, "qd": response.qd, "qdd": response.qdd, "design": z[:self.nb]}
        if self.has_peak:
            values["peak"] = z[self.nb:]
        return layout.pack(values)

    def _evaluated(self, z):
        """(response, w, cost, g) at z, cached on the last few z (optimizers ask repeatedly)."""
        z = np.asarray(z, dtype=float)
        key = z.tobytes()
        if key not in self._cache:
            response = self.response(z[:self.nb])
            w = self._w(response, z)
            cost_terms, g = self.functions.evaluate(w)
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = {"response": response, "w": w, "cost": float(np.sum(cost_terms)),
                                "g": np.asarray(g, dtype=float)}
        return self._cache[key]

    def values(self, z):
        """(cost, g) at z: one Newmark integration (cached)."""
        entry = self._evaluated(z)
        return entry["cost"], entry["g"]

    def start(self, design=None):
        """z at a design (default the problem's start, clipped to the bounds); beta = max_j |r(t_j)|."""
        design = self.problem.design_start() if design is None else np.asarray(design, dtype=float)
        if design.shape != (self.nb,):
            raise ValueError(f"initial_design must have {self.nb} entries "
                             f"({', '.join(self.problem.design_names)}); got shape {design.shape}")
        z = np.concatenate([np.clip(design, self.lbz[:self.nb], self.ubz[:self.nb]), [0.0] * self.has_peak])
        if self.has_peak:
            r = self.response(z[:self.nb])
            z[self.nb] = float(np.max(np.abs(np.asarray(self.problem.cost.peak(r)))))
        return z

    # -- gradients (Section 4.2) ---------------------------------------------------------------
    def trace_functions(self):
        """Set up the sparse Jacobian of the functions of w: its pattern traced once by CasADi."""
        if self._w_jacobian is None:
            w_sym = ca.SX.sym("w", self.functions.layout.size)
            cost_terms, g = self.functions.evaluate(w_sym)
            self._n_cost_terms = cost_terms.numel()
            rows, cols = ca.jacobian(ca.vertcat(cost_terms, g), w_sym).sparsity().get_triplet()
            pattern = sp.csc_matrix((np.ones(len(rows), dtype=bool), (rows, cols)),
                                    shape=(self._n_cost_terms + self.n_g, w_sym.numel()))
            self._w_jacobian = ComplexStepJacobian(
                lambda w: np.concatenate([np.ravel(v) for v in self.functions.evaluate(w)]), pattern)

    def _function_jacobian(self, w):
        """Sparse d[cost; g]/dw (m = 1 + n_g rows) by coloured complex steps."""
        self.trace_functions()
        J = self._w_jacobian(w).tocsr()
        # the functions psi: the cost (sum of its terms) and each constraint row
        return sp.vstack([sp.csr_matrix(J[:self._n_cost_terms].sum(axis=0)), J[self._n_cost_terms:]]).tocsr()

    def choose_method(self, method: str) -> str:
        check_choice("gradient", method, GRADIENT_METHODS)
        if method == "auto":
            return "direct" if self.nb <= 1 + self.n_g else "adjoint"
        return method

    def gradients(self, z, method: str = "auto"):
        """(cost, g, dcost/dz (nz), dg/dz (n_g, nz)) with the DSA ``method`` ("direct" or "adjoint")."""
        method = self.choose_method(method)
        entry = self._evaluated(z)
        if method not in entry:
            entry[method] = self._gradients(entry, method)
        return (entry["cost"], entry["g"]) + entry[method]

    def _gradients(self, entry, method):
        self.counts["gradients"] += 1
        layout, K, n = self.functions.layout, self.nodes, self.n
        G = self._function_jacobian(entry["w"])                     # (m, size of w), m = 1 + n_g
        columns = {name: G[:, b.slice] for name, b in layout.blocks.items()}
        partials = residual_partials(self.problem.model, entry["response"], self.problem.design_names)
        if method == "direct":
            dq, dqd, dqdd = direct_sensitivities(partials, self.h, self.beta, self.gamma)
            implicit = sum(np.asarray(columns[name] @ d.reshape(K * n, self.nb))
                           for name, d in (("q", dq), ("qd", dqd), ("qdd", dqdd)))
        else:
            per_node = [columns[name].T.toarray().reshape(K, n, -1) for name in ("q", "qd", "qdd")]
            implicit = adjoint_gradients(partials, *per_node, self.h, self.beta, self.gamma)
        dz = np.hstack([columns["design"].toarray() + implicit] +
                       ([columns["peak"].toarray()] if self.has_peak else []))
        return dz[0], dz[1:]

    def finite_differences(self, z, step: float = FD_STEP):
        """(cost, g, dcost/dz, dg/dz) by central differences, step ``step * max(1, |z_i|)``.

        Only the design entries need new simulations (1 + 2 nb in all): beta does not enter the
        response, so its differences re-evaluate the functions on the response at z.
        """
        z = np.asarray(z, dtype=float)
        cost, g = self.values(z)
        response = self._evaluated(z)["response"]
        dz = np.zeros((1 + self.n_g, self.nz))
        for i in range(self.nz):
            delta = step * max(1.0, abs(z[i]))
            plus, minus = z.copy(), z.copy()
            plus[i] += delta
            minus[i] -= delta
            if i < self.nb:
                (fp, gp), (fm, gm) = self.values(plus), self.values(minus)
            else:
                (fp, gp), (fm, gm) = self._functions_on(response, plus), self._functions_on(response, minus)
            dz[:, i] = (np.concatenate([[fp], gp]) - np.concatenate([[fm], gm])) / (2 * delta)
        return cost, g, dz[0], dz[1:]

    def _functions_on(self, response, z):
        """(cost, g) of the functions at z on a given response (no simulation)."""
        cost_terms, g = self.functions.evaluate(self._w(response, z))
        return float(np.sum(cost_terms)), np.asarray(g, dtype=float)

    # -- the same recursion, symbolically (CasADi path) ---------------------------------------------
    def newton_steps(self, setting="auto") -> int:
        """Newton steps per time step in the symbolic recursion: 1 when R is affine in (q, qd, qdd)."""
        if setting != "auto":
            steps = int(check_finite_scalar("newton_steps", setting, positive=True))
            return steps
        n, model = self.n, self.problem.model
        q, qd, qdd = (ca.SX.sym(s, n, 1) for s in ("q", "qd", "qdd"))
        b = ca.SX.sym("b", self.nb)
        p = self.problem.parameters([b[i] for i in range(self.nb)])
        u = self.functions.fixed_forces()
        r = model.residual(self.t[:1], q, qd, qdd, xp.constant(u[:, :1], q) if u is not None else None, p)
        states = ca.vertcat(q, qd, qdd)
        affine = not ca.depends_on(ca.jacobian(r, states), states)
        return 1 if affine else 4

    def symbolic(self, z, newton_steps: int):
        """(cost, g) as CasADi SX of the decision vector z (SX): Newmark built step by step."""
        model, n, h, t = self.problem.model, self.n, self.h, self.t
        u = self.functions.fixed_forces()
        z_local = ca.SX.sym("z", self.nz)
        p = self.problem.parameters([z_local[i] for i in range(self.nb)])
        q0, qd0 = (ca.SX(ca.DM(np.asarray(v, dtype=float))) for v in self.problem.initial_state)
        u_at = (lambda k: xp.constant(u[:, k:k + 1], q0)) if u is not None else (lambda k: None)  # noqa: E731
        a0 = ca.Function("qdd0", [z_local], [model.forward_dynamics(t[:1], q0, qd0, u_at(0), p)])
        qs, qds, qdds = [q0], [qd0], [a0(z)]
        q_k, qd_k, qdd_k, a = (ca.SX.sym(s, n) for s in ("q_k", "qd_k", "qdd_k", "a"))
        for k in range(self.nodes - 1):
            # one step of (N3) in local symbols, wrapped as a Function and inlined on the history
            q1, qd1 = newmark_update(q_k, qd_k, qdd_k, a, h, self.beta, self.gamma)
            r = model.residual(t[k + 1:k + 2], q1, qd1, a, u_at(k + 1), p)
            newton = ca.Function("newton", [a, q_k, qd_k, qdd_k, z_local], [r, ca.jacobian(r, a)])
            guess = qdd_k
            for _ in range(newton_steps):
                r_value, S_value = newton(guess, q_k, qd_k, qdd_k, z_local)
                guess = guess - ca.solve(S_value, r_value)
            q_next, qd_next = newmark_update(q_k, qd_k, qdd_k, guess, h, self.beta, self.gamma)
            step = ca.Function("step", [q_k, qd_k, qdd_k, z_local], [q_next, qd_next, guess])
            q_new, qd_new, a_new = step(qs[-1], qds[-1], qdds[-1], z)
            qs.append(q_new)
            qds.append(qd_new)
            qdds.append(a_new)
        w = ca.vertcat(*[ca.vec(ca.horzcat(*cols)) for cols in (qs, qds, qdds)], z)
        cost_terms, g = self.functions.evaluate(w)
        return ca.sum1(cost_terms), g

    # -- scaling (as in dynopt_lite.nlp) -----------------------------------------------------------
    def scaling(self, z0, enabled: bool = True, method: str = "auto"):
        """(s_z, s_g, s_f): z = s_z * y, rows multiplied by s_g, cost by s_f."""
        if not enabled:
            return np.ones(self.nz), np.ones(self.n_g), 1.0
        finite = np.isfinite(self.lbz) & np.isfinite(self.ubz)
        s_z = np.where(finite, np.maximum(np.abs(self.lbz), np.abs(self.ubz)), np.maximum(np.abs(z0), 1e-3))
        _, _, df, dg = self.gradients(z0, method)
        row = np.max(np.abs(dg * s_z), axis=1, initial=0.0)
        s_g = 1.0 / np.where(row > 1e-12, row, 1.0)
        f_max = np.max(np.abs(df * s_z), initial=0.0)
        return s_z, s_g, (1.0 / f_max if f_max > 1.0 else 1.0)


# -- public helpers for lessons ----------------------------------------------------------------
def newmark_response(problem: Problem, design=None, nodes: int = 101, beta: float = 0.25,
                     gamma: float = 0.5) -> NewmarkResponse:
    """Nodal response of Newmark's method (N1)-(N3) for a design (default: the problem's start).

    Returns a :class:`~dynopt_lite.sensitivity.NewmarkResponse` (t, q, qd, qdd, u, p,
    newton_iterations) on the uniform grid of ``nodes`` points; forces fixed at ``force_start``.
    """
    if problem.initial_state is None:
        raise ValueError(f"newmark_response: problem {problem.name!r} has no initial_state")
    nodes = check_nodes(nodes)
    t = np.linspace(0.0, problem.horizon, nodes)
    design = problem.design_start() if design is None else np.asarray(design, dtype=float)
    if design.shape != (len(problem.design),):
        raise ValueError(f"design must have {len(problem.design)} entries "
                         f"({', '.join(problem.design_names)}); got shape {design.shape}")
    u = np.tile(problem.force_start[:, None], (1, nodes)) if problem.model.nu else None
    q0, qd0 = problem.initial_state
    return integrate_newmark(problem.model, t, q0, qd0, u, problem.parameters(design), beta, gamma)


@dataclass
class DesignGradients:
    """Values and dense gradients of the conventional formulation's functions at z = (b, beta).

    Attributes
    ----------
    z : ndarray (nz,)
    cost : float
    constraints : ndarray (n_g,)
    cost_gradient : ndarray (nz,)
    constraint_jacobian : ndarray (n_g, nz)
    method : str
        "fd", "direct" or "adjoint".
    time_s : float
        Wall time of the evaluation (values and gradients), s.
    simulations : int
        Newmark integrations it took (1 for direct and adjoint, 1 + 2 nz for central differences).
    groups : list of (name, slice)
        Constraint group rows.
    """

    z: np.ndarray
    cost: float
    constraints: np.ndarray
    cost_gradient: np.ndarray
    constraint_jacobian: np.ndarray
    method: str
    time_s: float
    simulations: int
    groups: list


def design_gradients(problem: Problem, design=None, nodes: int = 101, method: str = "direct",
                     peak_bound: float | None = None, beta: float = 0.25, gamma: float = 0.5,
                     fd_step: float = FD_STEP) -> DesignGradients:
    """Cost, constraints and their gradients with respect to z = (b, beta) by ``method``.

    Parameters
    ----------
    problem : Problem
    design : array (nb,), optional
        Default: the problem's starting design.
    nodes : int
    method : {"direct", "adjoint", "fd", "auto"}
        Direct differentiation or adjoint method of the Newmark recursion, or central differences
        (relative step ``fd_step``).
    peak_bound : float, optional
        The artificial variable beta of a peak cost (default: max_j |r(t_j)| at the design).
    """
    check_choice("method", method, ("fd",) + GRADIENT_METHODS)
    conv = Conventional(problem, nodes, beta, gamma)
    z = conv.start(design)
    if peak_bound is not None and conv.has_peak:
        z[conv.nb] = check_finite_scalar("peak_bound", peak_bound)
    conv.trace_functions()                       # one-off set-up, left out of the timing
    conv.counts["simulations"] = 0
    start = time.perf_counter()
    if method == "fd":
        cost, g, df, dg = conv.finite_differences(z, fd_step)
    else:
        method = conv.choose_method(method)
        cost, g, df, dg = conv.gradients(z, method)
    elapsed = time.perf_counter() - start
    groups = [(group.name, group.slice) for group in conv.functions.groups]
    return DesignGradients(z, cost, g, df, dg, method, elapsed, conv.counts["simulations"], groups)


# -- solving ------------------------------------------------------------------------------------
def solve_conventional(problem: Problem, nodes: int = 101, backend: str = "scipy", solver: str = "slsqp",
                       verbose: bool = False, gradient: str = "auto", beta: float = 0.25, gamma: float = 0.5,
                       newton_tol: float = 1e-12, newton_max_iter: int = 25, newton_steps="auto",
                       initial_design=None, scaling: bool = True, **options) -> Solution:
    """Solve the nested problem (Section 4) by the SciPy path (DSA gradients) or the CasADi path (AD).

    Parameters
    ----------
    problem : Problem
    nodes : int
        Grid points N + 1 of the Newmark integration and of the point-wise constraints.
    backend : {"scipy", "casadi"}
    solver : str
        scipy: "slsqp" or "trust-constr" (BFGS Hessians); casadi: "ipopt" or "sqpmethod".
    gradient : {"auto", "direct", "adjoint"}
        DSA method of the SciPy path ("auto": the one with fewer recursions).
    beta, gamma : float
        Newmark parameters.
    newton_tol, newton_max_iter : float, int
        Newton's method per step of the numeric integration.
    newton_steps : "auto" or int
        Newton steps per time step in the symbolic (CasADi) recursion (see the module docstring).
    initial_design : array (nb,) or Solution, optional
        Starting design (default ``problem.design_start()``; a Solution of any formulation: its
        design, a warm start); the starting beta is max_j |r(t_j)|. (``solve``'s ``initial_guess``
        and ``scaling`` arguments do not reach this function: pass these as formulation options.)
    scaling : bool
        Scale variables, rows and cost (both backends).
    **options
        Solver options (SciPy ``maxiter``..., CasADi ``"ipopt.max_iter"``...).
    """
    check_choice("backend", backend, SOLVERS)
    check_choice(f"solver for backend {backend!r}", solver, SOLVERS[backend])
    if not isinstance(scaling, bool):
        raise TypeError(f"scaling must be True or False; got {scaling!r}")
    if not problem.design:
        raise ValueError(f"the conventional formulation optimizes design variables only, and problem "
                         f"{problem.name!r} has none; use newmark_response to simulate it")
    build_start = time.perf_counter()
    conv = Conventional(problem, nodes, beta, gamma, newton_tol, newton_max_iter)
    method = conv.choose_method(gradient)
    z0 = conv.start(initial_design.design_vector if isinstance(initial_design, Solution) else initial_design)
    s_z, s_g, s_f = conv.scaling(z0, scaling, method)
    if backend == "casadi":
        steps = conv.newton_steps(newton_steps)
        y = ca.SX.sym("y", conv.nz)
        f, g = conv.symbolic(y * ca.DM(s_z), steps)
        scaled = _ScaledCasadiProblem(y, s_f * f, g * ca.DM(s_g), conv, s_z, s_g)
    build_time = time.perf_counter() - build_start
    solve_start = time.perf_counter()
    try:
        if backend == "casadi":
            from ..solvers.casadi_backend import solve as casadi_solve
            if solver == "sqpmethod" and "qpsol" not in options:
                options = {**options, **SQP_QP_DEFAULTS}
            raw = casadi_solve(scaled, solver, z0 / s_z, options, verbose=verbose)
        else:
            raw = _solve_scipy(conv, solver, method, z0, s_z, s_g, s_f, options, verbose)
    except NewmarkConvergenceError as err:
        raw = RawResult(z0 / s_z, False, "newmark_failed", str(err), 0)
    solve_time = time.perf_counter() - solve_start
    z = np.clip(raw.y * s_z, conv.lbz, conv.ubz)
    stats = {"newton_steps": steps} if backend == "casadi" else {"gradient": method}
    options_used = {"gradient": gradient, "beta": conv.beta, "gamma": conv.gamma, "newton_tol": conv.newton_tol,
                    "newton_max_iter": conv.newton_max_iter, "newton_steps": newton_steps, "scaling": scaling}
    return _solution(conv, z, raw, backend, solver, build_time, solve_time, stats, s_g, options_used)


class _ScaledCasadiProblem:
    """What :func:`dynopt_lite.solvers.casadi_backend.solve` needs of an NLP."""

    parameter_names = ()          # no NLP parameters: the model parameters are fixed numbers here

    def __init__(self, y, f, g, conv, s_z, s_g):
        self._problem, self.conv, self.s_z, self.s_g = (y, f, g), conv, s_z, s_g

    def casadi_problem(self):
        return self._problem

    def scaled_bounds(self):
        c = self.conv
        return c.lbz / self.s_z, c.ubz / self.s_z, c.lbg * self.s_g, c.ubg * self.s_g


def _solve_scipy(conv: Conventional, solver, method, z0, s_z, s_g, s_f, options, verbose) -> RawResult:
    """SLSQP or trust-constr (BFGS) in scaled variables y = z / s_z with the DSA gradients."""
    scaled_g = lambda y: conv.values(y * s_z)[1] * s_g                                  # noqa: E731
    scaled_jac = lambda y: conv.gradients(y * s_z, method)[3] * s_g[:, None] * s_z      # noqa: E731
    cost = lambda y: s_f * conv.values(y * s_z)[0]                                      # noqa: E731
    cost_grad = lambda y: s_f * conv.gradients(y * s_z, method)[2] * s_z                # noqa: E731
    bounds = Bounds(conv.lbz / s_z, conv.ubz / s_z)
    lbg, ubg = conv.lbg * s_g, conv.ubg * s_g
    y0 = z0 / s_z
    if solver == "slsqp":
        equality = lbg == ubg
        constraints = [NonlinearConstraint(lambda y, rows=rows: scaled_g(y)[rows], lbg[rows], ubg[rows],
                                           jac=lambda y, rows=rows: scaled_jac(y)[rows])
                       for rows in (np.flatnonzero(equality), np.flatnonzero(~equality)) if rows.size]
        opts = {"maxiter": 500, "ftol": 1e-12, "disp": verbose}
        opts.update(options)
        result, timeout = minimize_within(opts, fun=cost, x0=y0, jac=cost_grad, bounds=bounds,
                                          constraints=constraints, method="SLSQP")
        if timeout is not None:
            return timeout
        return RawResult(result.x, bool(result.success), _slsqp_status(result), str(result.message),
                         int(result.nit))
    constraint = NonlinearConstraint(scaled_g, lbg, ubg, jac=scaled_jac, hess=BFGS())
    opts = {"maxiter": 2000, "gtol": 1e-12, "xtol": 1e-12, "verbose": 2 if verbose else 0,
            "initial_barrier_parameter": 1e-8, "initial_barrier_tolerance": 1e-8}
    opts.update(options)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="delta_grad == 0.0")
        result, timeout = minimize_within(opts, fun=cost, x0=y0, jac=cost_grad, hess=BFGS(), bounds=bounds,
                                          constraints=[constraint], method="trust-constr")
    if timeout is not None:
        return timeout
    success = result.status in (1, 2) and result.constr_violation < FEASIBILITY_TOLERANCE
    status = {0: "iteration_limit", 1: "converged_gradient", 2: "converged_step"}.get(result.status,
                                                                                     str(result.status))
    return RawResult(result.x, success, status, str(result.message), int(result.nit))


def _solution(conv: Conventional, z, raw: RawResult, backend, solver, build_time, solve_time, extra, s_g,
              formulation_options):
    """A Solution at z: values from the converged numeric Newmark response, violations at the nodes.

    Feasibility is judged as in :func:`dynopt_lite.api.solve`: in the row units the solver saw
    (rows scaled by ``s_g``); the reported violations are in SI units."""
    problem, f = conv.problem, conv.functions
    try:
        entry = conv._evaluated(z)
    except NewmarkConvergenceError as err:
        raise RuntimeError(f"conventional: the final design does not simulate: {err}") from None
    cost, g, response = entry["cost"], entry["g"], entry["response"]
    violations, times = grid_violations(f.groups, conv.lbg, conv.ubg, g)
    success, status, message = verdict(raw, violations, times, is_feasible(conv.lbg, conv.ubg, g, s_g))
    n_eq = int(np.sum(conv.lbg == conv.ubg))
    stats = {"iterations": raw.iterations, "wall_time_s": solve_time, "build_time_s": build_time,
             "n_variables": conv.nz, "n_equality": n_eq, "n_inequality": conv.n_g - n_eq,
             "jac_nnz": conv.n_g * conv.nz,            # the Jacobian is dense
             "peak_index": conv.nb if conv.has_peak else None,
             "simulations": conv.counts["simulations"], "gradient_evaluations": conv.counts["gradients"],
             "newmark": {"beta": conv.beta, "gamma": conv.gamma}, **extra}
    design = {name: float(z[i]) for i, name in enumerate(problem.design_names)}
    return Solution(problem=problem, formulation="conventional", backend=backend, solver=solver,
                    nodes=conv.nodes, design=design, cost=cost, status=status, message=message,
                    success=success, t=conv.t, q=response.q, qd=response.qd, qdd=response.qdd,
                    u=response.u, stats=stats, violations=violations, violation_times=times,
                    interpolant=cubic_hermite(conv.t, response.q, response.qd, response.qdd, response.u),
                    z=z, formulation_options=formulation_options)
