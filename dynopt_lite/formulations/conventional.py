"""Conventional (nested) formulation: only the design is optimized (Wang & Arora, Section 4).

Section 4.1: the state is an implicit function of the design b. Every evaluation integrates the
equations of motion (Eq. 2.1.2) by Newmark's method (:mod:`dynopt_lite.formulations.sensitivity`,
relations (N1)-(N3); average acceleration beta = 1/4, gamma = 1/2 by default) on the uniform grid of
``nodes`` points, and the problem's functions are evaluated at the grid points exactly as in the
simultaneous formulations (:class:`~dynopt_lite.formulations.base.Transcription` is reused for that):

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

It enters :func:`dynopt_lite.api.solve` like every formulation: :class:`Conventional` is its registry
entry and :class:`ConventionalNLP` the NLP-like object the backends solve, scaled by the one rule of
:func:`dynopt_lite.nlp.choose_scaling`.

* SciPy path: values by one Newmark integration and gradients by the design sensitivity analysis;
  the NLP has no exact Hessian, so the default SciPy solver is SLSQP (dense SQP, suits the few
  variables here) and trust-constr runs with BFGS updates
  (:data:`dynopt_lite.solvers.scipy_backend.QUASI_NEWTON_OPTIONS`).
* CasADi path: the same recursion is built symbolically and IPOPT (or sqpmethod) gets exact first and
  second derivatives by algorithmic differentiation. Each step's equation (N3) is solved by a fixed
  number of Newton steps from qdd_k (``newton_steps``): for models whose residual is affine in
  (q, qd, qdd) one step is exact, and ``"auto"`` uses 1; otherwise ``"auto"`` uses 4 and AD
  differentiates the truncated iteration (its derivatives converge with it). The reported
  trajectories and values are always those of the converged numeric Newmark response.
  ``sqpmethod`` uses the QP solver ipqp here (:data:`SQP_QP_DEFAULTS`, a solver default of the entry).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .. import xp
from ..derivatives import ComplexStepJacobian
from ..nlp import choose_scaling
from ..problem import Problem
from ..validation import check_choice, check_finite_scalar, check_nodes
from .base import Layout, Transcription
from .interpolation import cubic_hermite
from .sensitivity import (
    NewmarkConvergenceError,
    NewmarkResponse,
    adjoint_gradients,
    direct_sensitivities,
    integrate_newmark,
    newmark_update,
    residual_partials,
)

GRADIENT_METHODS = ("auto", "direct", "adjoint")
#: sqpmethod's QP solver here: the QP is dense (nz variables, every grid-point row), which CasADi's
#: interior-point ipqp handles far faster than qrqp's active set (benchmarks/README.md)
SQP_QP_DEFAULTS = {
    "qpsol": "ipqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
}
#: SLSQP defaults: the few variables allow a tight tolerance
SLSQP_DEFAULTS = {"maxiter": 500, "ftol": 1e-12}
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
        return (q, self.layout.view(w, "qd"), self.layout.view(w, "qdd"), xp.constant(u, q) if u is not None else None)

    def defects(self, w, p):
        return []


class Conventional:
    """The nested problem on a grid, and the formulation's registry entry (see
    :mod:`dynopt_lite.formulations`): values and gradients of the cost and constraints in z = (b, beta).

    Parameters
    ----------
    problem : Problem
        Needs ``initial_state`` and, for solving, at least one design variable (``nb = 0`` still
        simulates).
    nodes : int
        Grid points N + 1.
    gradient : {"auto", "direct", "adjoint"}
        Design sensitivity analysis of the SciPy path ("auto": the one with fewer recursions).
    beta, gamma : float
        Newmark parameters (0 <= beta <= 1/2, 0 <= gamma <= 1).
    newton_tol, newton_max_iter : float, int
        Newton's method on each step of the numeric integration (see
        :func:`~dynopt_lite.formulations.sensitivity.integrate_newmark`).
    newton_steps : "auto" or int
        Newton steps per time step in the symbolic (CasADi) recursion (see the module docstring).
    """

    name = "conventional"
    #: no exact Lagrangian Hessian on the SciPy path (the DSA gives first derivatives)
    exact_hessian = False
    #: only a design starts it: every evaluation simulates, so a trajectory has no place
    trajectory_guess = False
    #: Newmark's average acceleration: four grid points per period of the fastest mode
    resolution_limit = np.pi / 2
    #: bytes per scalar of the recursion (q, qd, qdd at the nodes) or constraint row: the CasADi path
    #: builds the recursion step by step as SX functions (measured: see :mod:`dynopt_lite.gridcheck`)
    memory_per_grid_scalar: ClassVar[dict[str, float]] = {"casadi": 70000.0, "scipy": 450.0}

    def __init__(
        self,
        problem: Problem,
        nodes: int,
        gradient: str = "auto",
        beta: float = 0.25,
        gamma: float = 0.5,
        newton_tol: float = 1e-12,
        newton_max_iter: int = 25,
        newton_steps="auto",
    ):
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
        if problem.initial_state is None:
            raise ValueError(
                f"the conventional formulation integrates from problem.initial_state, but "
                f"problem {problem.name!r} has none; give initial_state=(q0, qd0)"
            )
        self.gradient = check_choice("gradient", gradient, GRADIENT_METHODS)
        self.beta = check_finite_scalar("beta (Newmark)", beta, nonnegative=True)
        self.gamma = check_finite_scalar("gamma (Newmark)", gamma, nonnegative=True)
        if self.beta > 0.5 or self.gamma > 1.0:
            raise ValueError(
                f"Newmark parameters must satisfy 0 <= beta <= 1/2 and 0 <= gamma <= 1; "
                f"got beta = {beta}, gamma = {gamma}"
            )
        self.newton_tol = check_finite_scalar("newton_tol", newton_tol, positive=True)
        self.newton_max_iter = int(check_finite_scalar("newton_max_iter", newton_max_iter, positive=True))
        if newton_steps != "auto":
            newton_steps = int(check_finite_scalar("newton_steps", newton_steps, positive=True))
        self.newton_steps_setting = newton_steps
        self.problem = problem
        # the functions: the problem without its initial-state group (the integration imposes it)
        self.functions = NodalFunctions(problem.replace(initial_state=None), check_nodes(nodes))
        f = self.functions
        self.t, self.h, self.nodes, self.n, self.nb = f.t, f.h, f.nodes, f.n, f.nb
        self.has_peak = f.has_peak
        self.layout = Layout()
        design = f.layout.blocks["design"]
        self.layout.add("design", self.nb, 1, design.lower, design.upper)
        if self.has_peak:
            self.layout.add("peak", 1, 1, 0.0, np.inf)
        self.nz = self.layout.size
        self.lbz, self.ubz = self.layout.lower(), self.layout.upper()
        self.groups = f.groups
        self.lbg, self.ubg = f.constraint_bounds()
        self.n_g = self.lbg.size
        self._w_jacobian = None
        self._cache = {}
        self.counts = {"simulations": 0, "gradients": 0}
        self.path_stats = {}

    # -- the registry entry (see dynopt_lite.formulations) -------------------------------------------
    @classmethod
    def applies_to(cls, problem) -> bool:
        """It optimizes design variables only: problems with at least one."""
        return bool(problem.design_names)

    @classmethod
    def solver_defaults(cls, backend: str, solver: str) -> dict:
        """sqpmethod: the QP solver ipqp (:data:`SQP_QP_DEFAULTS`); SLSQP: :data:`SLSQP_DEFAULTS`."""
        if (backend, solver) == ("casadi", "sqpmethod"):
            return {**SQP_QP_DEFAULTS, "qpsol_options": dict(SQP_QP_DEFAULTS["qpsol_options"])}
        if (backend, solver) == ("scipy", "slsqp"):
            return dict(SLSQP_DEFAULTS)
        return {}

    @classmethod
    def grid_size(cls, problem, nodes: int, **options) -> float:
        """Scalars of the symbolic recursion (q, qd, qdd at every node) plus constraint rows on
        ``nodes`` grid points, extrapolated from two small builds."""
        small = [cls(problem, k, **options) for k in (5, 9)]
        sizes = [c.functions.layout.size + c.n_g for c in small]
        return sizes[0] + (sizes[1] - sizes[0]) / 4 * (nodes - 5)

    @classmethod
    def stored_interpolant(cls, solution, problem):
        """The cubic Hermite interpolant of the stored nodal response (the problem is not needed)."""
        return cubic_hermite(solution.t, solution.q, solution.qd, solution.qdd, solution.u)

    def initial_guess(self, trajectory, design):
        """z at ``design`` (a trajectory has no place here: see :attr:`trajectory_guess`)."""
        return self.start(design)

    def make_nlp(self, z0, scaling: bool = True) -> ConventionalNLP:
        """The NLP-like object the backends solve (needs at least one design variable)."""
        if not self.nb:
            raise ValueError(
                f"the conventional formulation optimizes design variables only, and problem "
                f"{self.problem.name!r} has none; use newmark_response to simulate it"
            )
        return ConventionalNLP(self, z0, scaling)

    def numeric_node_values(self, z):
        """(q, qd, qdd, u) of the converged Newmark response at the design of z."""
        response = self._evaluated(z)["response"]
        return response.q, response.qd, response.qdd, response.u

    def interpolant(self, z):
        """Cubic Hermite through the nodal response (qdd and u linear)."""
        return cubic_hermite(self.t, *self.numeric_node_values(z))

    def solution_stats(self) -> dict:
        """Simulations and gradient evaluations so far, the Newmark parameters, and the path's
        setting (``gradient`` on the SciPy path, ``newton_steps`` on the CasADi path)."""
        return {
            "simulations": self.counts["simulations"],
            "gradient_evaluations": self.counts["gradients"],
            "newmark": {"beta": self.beta, "gamma": self.gamma},
            **self.path_stats,
        }

    def jacobian_structure(self):
        """The dense pattern of dg/dz and its labelled row groups and column blocks."""
        rows = [(g.name, g.start, g.start + g.size) for g in self.groups if g.size]
        cols = [(b.name, b.start, b.start + b.size) for b in self.layout.blocks.values() if b.size]
        return sp.csr_matrix(np.ones((self.n_g, self.nz), dtype=bool)), (rows, cols)

    # -- z <-> w -------------------------------------------------------------------------------
    def response(self, design) -> NewmarkResponse:
        """Newmark response (N1)-(N3) at the design (array nb)."""
        self.counts["simulations"] += 1
        q0, qd0 = self.problem.initial_state
        return integrate_newmark(
            self.problem.model,
            self.t,
            q0,
            qd0,
            self.functions.fixed_forces(),
            self.problem.parameters(np.asarray(design, dtype=float)),
            self.beta,
            self.gamma,
            self.newton_tol,
            self.newton_max_iter,
        )

    def _w(self, response, z):
        layout = self.functions.layout
        values = {"q": response.q, "qd": response.qd, "qdd": response.qdd, "design": z[: self.nb]}
        if self.has_peak:
            values["peak"] = z[self.nb :]
        return layout.pack(values)

    def _evaluated(self, z):
        """(response, w, cost, g) at z, cached on the last few z (optimizers ask repeatedly)."""
        z = np.asarray(z, dtype=float)
        key = z.tobytes()
        if key not in self._cache:
            response = self.response(z[: self.nb])
            w = self._w(response, z)
            cost_terms, g = self.functions.evaluate(w)
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = {
                "response": response,
                "w": w,
                "cost": float(np.sum(cost_terms)),
                "g": np.asarray(g, dtype=float),
            }
        return self._cache[key]

    def values(self, z):
        """(cost, g) at z: one Newmark integration (cached)."""
        entry = self._evaluated(z)
        return entry["cost"], entry["g"]

    def start(self, design=None):
        """z at a design (default the problem's start, clipped to the bounds); beta = max_j |r(t_j)|."""
        design = self.problem.design_start() if design is None else np.asarray(design, dtype=float)
        if design.shape != (self.nb,):
            raise ValueError(
                f"the starting design must have {self.nb} entries "
                f"({', '.join(self.problem.design_names)}); got shape {design.shape}"
            )
        z = np.concatenate([np.clip(design, self.lbz[: self.nb], self.ubz[: self.nb]), [0.0] * self.has_peak])
        if self.has_peak:
            r = self.response(z[: self.nb])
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
            pattern = sp.csc_matrix(
                (np.ones(len(rows), dtype=bool), (rows, cols)), shape=(self._n_cost_terms + self.n_g, w_sym.numel())
            )
            self._w_jacobian = ComplexStepJacobian(
                lambda w: np.concatenate([np.ravel(v) for v in self.functions.evaluate(w)]), pattern
            )

    def _function_jacobian(self, w):
        """Sparse d[cost; g]/dw (m = 1 + n_g rows) by coloured complex steps."""
        self.trace_functions()
        J = self._w_jacobian(w).tocsr()
        # the functions psi: the cost (sum of its terms) and each constraint row
        return sp.vstack([sp.csr_matrix(J[: self._n_cost_terms].sum(axis=0)), J[self._n_cost_terms :]]).tocsr()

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
        G = self._function_jacobian(entry["w"])  # (m, size of w), m = 1 + n_g
        columns = {name: G[:, b.slice] for name, b in layout.blocks.items()}
        partials = residual_partials(self.problem.model, entry["response"], self.problem.design_names)
        if method == "direct":
            dq, dqd, dqdd = direct_sensitivities(partials, self.h, self.beta, self.gamma)
            implicit = sum(
                np.asarray(columns[name] @ d.reshape(K * n, self.nb))
                for name, d in (("q", dq), ("qd", dqd), ("qdd", dqdd))
            )
        else:
            per_node = [columns[name].T.toarray().reshape(K, n, -1) for name in ("q", "qd", "qdd")]
            implicit = adjoint_gradients(partials, *per_node, self.h, self.beta, self.gamma)
        dz = np.hstack(
            [columns["design"].toarray() + implicit] + ([columns["peak"].toarray()] if self.has_peak else [])
        )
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
    def newton_steps(self) -> int:
        """Newton steps per time step in the symbolic recursion: the ``newton_steps`` option, or with
        "auto" 1 when R is affine in (q, qd, qdd) and 4 otherwise."""
        if self.newton_steps_setting != "auto":
            return self.newton_steps_setting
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
        u_at = (lambda k: xp.constant(u[:, k : k + 1], q0)) if u is not None else (lambda k: None)  # noqa: E731
        a0 = ca.Function("qdd0", [z_local], [model.forward_dynamics(t[:1], q0, qd0, u_at(0), p)])
        qs, qds, qdds = [q0], [qd0], [a0(z)]
        q_k, qd_k, qdd_k, a = (ca.SX.sym(s, n) for s in ("q_k", "qd_k", "qdd_k", "a"))
        for k in range(self.nodes - 1):
            # one step of (N3) in local symbols, wrapped as a Function and inlined on the history
            q1, qd1 = newmark_update(q_k, qd_k, qdd_k, a, h, self.beta, self.gamma)
            r = model.residual(t[k + 1 : k + 2], q1, qd1, a, u_at(k + 1), p)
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


# -- public helpers for lessons ----------------------------------------------------------------
def newmark_response(
    problem: Problem, design=None, nodes: int = 101, beta: float = 0.25, gamma: float = 0.5
) -> NewmarkResponse:
    """Nodal response of Newmark's method (N1)-(N3) for a design (default: the problem's start).

    Returns a :class:`~dynopt_lite.formulations.sensitivity.NewmarkResponse` (t, q, qd, qdd, u, p,
    newton_iterations) on the uniform grid of ``nodes`` points; forces fixed at ``force_start``.
    """
    if problem.initial_state is None:
        raise ValueError(f"newmark_response: problem {problem.name!r} has no initial_state")
    nodes = check_nodes(nodes)
    t = np.linspace(0.0, problem.horizon, nodes)
    design = problem.design_start() if design is None else np.asarray(design, dtype=float)
    if design.shape != (len(problem.design),):
        raise ValueError(
            f"design must have {len(problem.design)} entries "
            f"({', '.join(problem.design_names)}); got shape {design.shape}"
        )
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


def design_gradients(
    problem: Problem,
    design=None,
    nodes: int = 101,
    method: str = "direct",
    peak_bound: float | None = None,
    beta: float = 0.25,
    gamma: float = 0.5,
    fd_step: float = FD_STEP,
) -> DesignGradients:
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
    conv = Conventional(problem, nodes, beta=beta, gamma=gamma)
    z = conv.start(design)
    if peak_bound is not None and conv.has_peak:
        z[conv.nb] = check_finite_scalar("peak_bound", peak_bound)
    conv.trace_functions()  # one-off set-up, left out of the timing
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


# -- the NLP the backends solve -----------------------------------------------------------------
class ConventionalNLP:
    """The nested problem as the backends see it, with the interface of :class:`dynopt_lite.nlp.NLP`.

    Variables z = (b, beta) = s_z * y, scaled by :func:`dynopt_lite.nlp.choose_scaling` with the DSA
    gradients at the start. :meth:`numeric` (the SciPy path) gives values by one Newmark integration
    and first derivatives by the design sensitivity analysis (no exact Hessian:
    ``exact_hessian = False``); :meth:`casadi_problem` (the CasADi path) builds the Newmark recursion
    symbolically. The model parameters are fixed numbers here: no NLP parameters.

    Parameters
    ----------
    conventional : Conventional
    z0 : array (nz,)
        Starting point (unscaled), clipped to the bounds.
    scaling : bool
    """

    exact_hessian = False
    parameter_names = ()
    n_f = 1

    def __init__(self, conventional: Conventional, z0, scaling: bool = True):
        conv = self.transcription = conventional
        self.layout, self.n_z, self.n_g = conv.layout, conv.nz, conv.n_g
        self.lbz, self.ubz, self.lbg, self.ubg = conv.lbz, conv.ubz, conv.lbg, conv.ubg
        self.z0 = np.clip(np.asarray(z0, dtype=float), self.lbz, self.ubz)
        self.method = conv.choose_method(conv.gradient)
        self.scaling = bool(scaling)
        self.s_z, self.s_g, self.s_f = np.ones(self.n_z), np.ones(self.n_g), 1.0
        if self.scaling:
            # the design by its starting magnitudes: the SciPy path's solvers here are quasi-Newton
            # (SLSQP, BFGS), whose first Hessian is the identity in the scaled variables; scaled by
            # its bounds, a unit step is many times the design and SLSQP's path is decided by round-off
            self.s_z, self.s_g, self.s_f = choose_scaling(
                self.layout.blocks.values(),
                self.z0,
                lambda z: conv.gradients(z, self.method)[2:],
                by_start=("design",),
            )

    @property
    def jacobian_nonzeros(self) -> int:
        """Entries of the dense constraint Jacobian dg/dz."""
        return self.n_g * self.n_z

    def constraint_jacobian_pattern(self) -> sp.csr_matrix:
        return self.transcription.jacobian_structure()[0]

    def scaled_bounds(self):
        return (self.lbz / self.s_z, self.ubz / self.s_z, self.lbg * self.s_g, self.ubg * self.s_g)

    def to_scaled(self, z):
        return np.asarray(z, dtype=float) / self.s_z

    def from_scaled(self, y):
        """z at the scaled point y, clipped to the bounds (the nested functions are defined on the
        design box only, e.g. positive masses)."""
        return np.clip(np.asarray(y, dtype=float) * self.s_z, self.lbz, self.ubz)

    def evaluate(self, z):
        """Unscaled (cost, g) at z by one Newmark integration."""
        try:
            return self.transcription.values(z)
        except NewmarkConvergenceError as err:
            raise RuntimeError(f"conventional: the design does not simulate: {err}") from None

    # -- CasADi path ------------------------------------------------------------------------------
    def casadi_problem(self):
        """Symbolic scaled problem (y, f, g): the Newmark recursion in CasADi SX."""
        conv = self.transcription
        steps = conv.newton_steps()
        conv.path_stats = {"newton_steps": steps}
        y = ca.SX.sym("y", self.n_z)
        f, g = conv.symbolic(y * ca.DM(self.s_z), steps)
        return y, self.s_f * f, g * ca.DM(self.s_g)

    def parameter_symbols(self):
        return ca.SX.sym("p", 0)

    def parameter_values(self) -> np.ndarray:
        return np.zeros(0)

    # -- SciPy path: this object is its own numeric evaluation ------------------------------------
    def numeric(self, derivatives: str | None = None) -> ConventionalNLP:
        """The SciPy path's evaluation in scaled variables (``cost``, ``constraints``,
        ``cost_gradient``, ``constraint_jacobian``): this object. Its gradients come from the design
        sensitivity analysis (formulation option ``gradient``), so the SciPy path's ``derivatives``
        engines of the simultaneous formulations do not apply: naming one is an error."""
        if derivatives is not None:
            raise ValueError(
                f"solver option derivatives={derivatives!r} does not apply to the conventional "
                "formulation: its gradients come from design sensitivity analysis; choose it with "
                "formulation_options={'gradient': 'direct' | 'adjoint' | 'auto'}"
            )
        self.transcription.path_stats = {"gradient": self.method}
        return self

    def cost(self, y):
        return self.s_f * self.transcription.values(y * self.s_z)[0]

    def constraints(self, y):
        return self.transcription.values(y * self.s_z)[1] * self.s_g

    def cost_gradient(self, y):
        return self.s_f * self.transcription.gradients(y * self.s_z, self.method)[2] * self.s_z

    def constraint_jacobian(self, y):
        dg = self.transcription.gradients(y * self.s_z, self.method)[3]
        return sp.csr_matrix(dg * self.s_g[:, None] * self.s_z)
