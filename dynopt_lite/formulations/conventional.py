"""Conventional (nested) formulation: only the design is optimized (Wang & Arora, Section 4).

Section 4.1: the state is an implicit function of the design b. The formulation is a
:class:`~dynopt_lite.formulations.base.Transcription` like the simultaneous ones, with no trajectory
blocks and no defect rows: its node values are the expressions of Newmark's recursion (Eq. 2.1.2
integrated by :mod:`dynopt_lite.formulations.sensitivity`, relations (N1)-(N3); average acceleration
beta = 1/4, gamma = 1/2 by default) on the grid of ``nodes`` (uniform, or the given node times: the
recursion steps h_k = t_{k+1} - t_k, second order in max h_k), and the problem's
functions are evaluated at the grid points exactly as in the simultaneous formulations:

    find      b (nb), and beta (1, only with a peak cost; not Newmark's beta)
    minimize  psi_0 = integral (trapezoidal at the nodes) + terminal + beta
    subject   boundary conditions on the integrated end states (the fixed initial state is not a
              constraint: the integration imposes it), design constraints (Eq. 2.2.2), point-wise
              constraints at every grid point (Eq. 2.2.3-2.2.8), -beta <= r(t_j) <= beta (min-max)

Section 4.2: gradients of every function by design sensitivity analysis of the discrete Newmark
recursion, ``gradient="direct"`` (one recursion per design variable) or ``"adjoint"`` (one per
function); ``"auto"`` (default) picks the one with fewer recursions. Point-wise constraints make the
number of functions m = 1 + n_g grow with the grid, so "auto" means "direct" unless nb > m. The
partial derivatives G_w of the functions in the nodal values come from
:class:`~dynopt_lite.formulations.nodal.NodalFunctions` (coloured complex steps).

Decision vector z: design b (nb) | beta (1, with a peak cost; ``stats["peak_index"] = nb``).
The constraint Jacobian dg/dz is dense (n_g x nz; ``stats["jac_nnz"]`` counts all its entries).
Constraint vector g: as in formulations/base.py without the formulation defects (and without the
initial-state group). Forces u, if the model has any, stay fixed at ``problem.force_start``: the
report's conventional formulation optimizes design variables only (Section 2.1).

Node values: a numeric z gives the converged numeric Newmark response (one integration, cached on the
last few z); a CasADi z gives the recursion built symbolically (:mod:`~.recursion`, ``newton_steps``
Newton steps per step: "auto" is 1 for a residual affine in the state, else 4). The reported
trajectories and values are always those of the converged numeric response. The NLP the solvers see is
:class:`~dynopt_lite.formulations.conventional_nlp.ConventionalNLP`: on the SciPy path its derivative
engine is the design sensitivity analysis (no exact Hessian: SLSQP by default, trust-constr with BFGS
updates), on the CasADi path IPOPT (or an SQP) differentiates the symbolic recursion.
``sqpmethod`` uses the QP solver ipqp here (:data:`SQP_QP_DEFAULTS`, a solver default of the entry).
"""

from __future__ import annotations

from typing import ClassVar

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .. import xp
from ..derivatives import ComplexStepJacobian
from ..problem import Problem
from ..validation import check_choice, check_finite_scalar
from . import first_order
from .base import Transcription
from .conventional_nlp import ConventionalNLP
from .interpolation import cubic_hermite
from .nodal import NodalFunctions
from .recursion import newton_steps_needed, symbolic_recursion
from .sensitivity import (
    GRADIENT_METHODS,
    NewmarkResponse,
    adjoint_gradients,
    design_gradients,
    direct_sensitivities,
    integrate_newmark,
    newmark_response,
    residual_partials,
)

#: sqpmethod's QP solver here: the QP is dense (nz variables, every grid-point row), which CasADi's
#: interior-point ipqp handles far faster than qrqp's active set (benchmarks/README.md)
SQP_QP_DEFAULTS = {
    "qpsol": "ipqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
}
#: SLSQP defaults: the few variables allow a tight tolerance
SLSQP_DEFAULTS = {"maxiter": 500, "ftol": 1e-12}
#: the solver defaults of this formulation, by (backend, solver)
SOLVER_DEFAULTS = {("casadi", "sqpmethod"): SQP_QP_DEFAULTS, ("scipy", "slsqp"): SLSQP_DEFAULTS}

__all__ = ["Conventional", "ConventionalNLP", "design_gradients", "newmark_response"]


class Conventional(Transcription):
    """The nested problem on a grid, and the formulation's registry entry (see
    :mod:`dynopt_lite.formulations`): values and gradients of the cost and constraints in z = (b, beta).

    Parameters
    ----------
    problem : Problem
        Needs ``initial_state`` and, for solving, at least one design variable (``nb = 0`` still
        simulates).
    nodes : int or array
        Grid points N + 1, or the node times (s).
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
    order = 2
    #: no exact Lagrangian Hessian on the SciPy path (the DSA gives first derivatives)
    exact_hessian = False
    #: only a design starts it: every evaluation simulates, so a trajectory has no place
    trajectory_guess = False
    #: the state is the recursion's expression, not a variable: no defects, no square system
    simultaneous = False
    #: its stability is that of its integrator
    step_map_formulation = "newmark"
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
        first_order.refuse(self.name, problem)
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
        # the functions of the nodal values: the problem without its initial-state group (the
        # integration imposes it)
        self.functions = NodalFunctions(problem.replace(initial_state=None), nodes)
        super().__init__(problem, nodes)
        self.nz = self.layout.size
        self.lbz, self.ubz = self.layout.lower(), self.layout.upper()
        self.lbg, self.ubg = self.constraint_bounds()
        self.n_g = self.lbg.size
        self._w_jacobian = None
        self._cache = {}
        self._symbolic = (None, None, None)
        self.counts = {"simulations": 0, "gradients": 0}
        self.path_stats = {}

    # -- the Transcription: no blocks and no defects of its own; node values of the recursion --------
    def declare(self):
        """No trajectory blocks: the layout is the design (and beta), added by the base class."""

    def defects(self, z, p):
        return []

    def imposed_boundary_conditions(self):
        """The problem's boundary conditions without the initial state (the integration imposes it)."""
        return self.functions.problem.all_boundary_conditions

    def node_values(self, z, p):
        """(q, qd, qdd, u) at the grid points: the numeric Newmark response at the design of a numeric
        z, the symbolic recursion of a CasADi z."""
        if xp.is_symbolic(z):
            return self._symbolic_node_values(z)
        response = self._response_at(z)
        return response.q, response.qd, response.qdd, response.u

    def numeric_node_values(self, z):
        """(q, qd, qdd, u) of the converged Newmark response at the design of z."""
        response = self.evaluated(z)["response"]
        return response.q, response.qd, response.qdd, response.u

    def initial_guess(self, trajectory, design):
        """z at ``design`` (a trajectory has no place here: see :attr:`trajectory_guess`)."""
        return self.start(design)

    def interpolant(self, z):
        """Cubic Hermite through the nodal response (qdd and u linear)."""
        return cubic_hermite(self.t, *self.numeric_node_values(z))

    # -- the registry entry (see dynopt_lite.formulations) -------------------------------------------
    @classmethod
    def applies_to(cls, problem) -> bool:
        """It optimizes design variables only: problems with at least one."""
        return bool(problem.design_names)

    @classmethod
    def solver_defaults(cls, backend: str, solver: str) -> dict:
        """sqpmethod: the QP solver ipqp (:data:`SQP_QP_DEFAULTS`); SLSQP: :data:`SLSQP_DEFAULTS`."""
        defaults = SOLVER_DEFAULTS.get((backend, solver), {})
        return {key: dict(value) if isinstance(value, dict) else value for key, value in defaults.items()}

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

    def make_nlp(self, z0, scaling: bool = True, parameters=()) -> ConventionalNLP:
        """The NLP-like object the solvers run on (needs at least one design variable; the model
        parameters are numbers here, so ``parameters`` must be empty)."""
        if tuple(parameters):
            raise ValueError(
                "the conventional formulation keeps the model parameters numeric: NLP parameters "
                f"{tuple(parameters)!r} do not apply; re-solve with a new problem instead"
            )
        if not self.nb:
            raise ValueError(
                f"the conventional formulation optimizes design variables only, and problem "
                f"{self.problem.name!r} has none; use newmark_response to simulate it"
            )
        return ConventionalNLP(self, z0, scaling)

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
        return sp.csr_matrix(np.ones((self.n_g, self.nz), dtype=bool)), self.jacobian_blocks()

    # -- the numeric response --------------------------------------------------------------------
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

    def _response_at(self, z) -> NewmarkResponse:
        entry = self._cache.get(np.asarray(z, dtype=float).tobytes())
        return entry["response"] if entry is not None else self.response(np.asarray(z, dtype=float)[: self.nb])

    def _w(self, response, z):
        values = {"q": response.q, "qd": response.qd, "qdd": response.qdd, "design": z[: self.nb]}
        if self.has_peak:
            values["peak"] = z[self.nb :]
        return self.functions.layout.pack(values)

    def evaluated(self, z):
        """(response, w, cost, g) at z, cached on the last few z (optimizers ask repeatedly)."""
        z = np.asarray(z, dtype=float)
        key = z.tobytes()
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            response = self.response(z[: self.nb])
            entry = self._cache[key] = {"response": response, "w": self._w(response, z)}
            cost_terms, g = self.evaluate(z)
            entry.update({"cost": float(np.sum(cost_terms)), "g": np.asarray(g, dtype=float)})
        return self._cache[key]

    def functions_on(self, response, z):
        """(cost, g) of the functions at z on a given response (no simulation)."""
        cost_terms, g = self.functions.evaluate(self._w(response, z))
        return float(np.sum(cost_terms)), np.asarray(g, dtype=float)

    def values(self, z):
        """(cost, g) at z: one Newmark integration (cached)."""
        entry = self.evaluated(z)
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
        entry = self.evaluated(z)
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

    # -- the same recursion, symbolically (CasADi path) ---------------------------------------------
    def newton_steps(self) -> int:
        """Newton steps per time step in the symbolic recursion: the ``newton_steps`` option, or with
        "auto" 1 when R is affine in (q, qd, qdd) and 4 otherwise (:func:`~.recursion.newton_steps_needed`)."""
        if self.newton_steps_setting != "auto":
            return self.newton_steps_setting
        return newton_steps_needed(self.problem, self.t, self.functions.fixed_forces())

    def symbolic(self, z, newton_steps: int):
        """(cost, g) as CasADi SX of the decision vector z (SX): the functions of the recursion's
        node values, Newmark built step by step with ``newton_steps`` Newton steps per step."""
        self._symbolic = (None, None, newton_steps)
        cost_terms, g = self.evaluate(z)
        return ca.sum1(cost_terms), g

    def _symbolic_node_values(self, z):
        """The recursion's node values at the symbolic z, built once per z."""
        if self._symbolic[0] is not z:
            steps = self._symbolic[2] if self._symbolic[2] is not None else self.newton_steps()
            self._symbolic = (z, self._recursion(z, steps), steps)
        return self._symbolic[1]

    def _recursion(self, z, newton_steps: int):
        """(q, qd, qdd, u) blocks (n, K) of the symbolic Newmark recursion at the SX z."""
        return symbolic_recursion(
            self.problem, self.t, self.h, self.functions.fixed_forces(), self.nz, z, newton_steps, self.beta, self.gamma
        )
