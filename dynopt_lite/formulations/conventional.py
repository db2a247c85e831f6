"""Conventional (nested) formulation: the state is integrated, the rest optimized (Wang & Arora, Section 4).

Section 4.1: the state is an implicit function of the variables theta = (forces' control values c,
free initial state x_0, design b). The formulation is a
:class:`~dynopt_lite.formulations.base.Transcription` like the simultaneous ones, with no trajectory
blocks and no defect rows: its node values are the expressions of Newmark's recursion (Eq. 2.1.2
integrated by :mod:`dynopt_lite.formulations.time_stepping`, relations (N1)-(N3); average acceleration
beta = 1/4, gamma = 1/2 by default) on the grid of ``nodes`` (uniform, or the given node times: the
recursion steps h_k = t_{k+1} - t_k, second order in max h_k), and the problem's
functions are evaluated at the grid points exactly as in the simultaneous formulations:

    find      c (nu M), x_0 (2 n, only without a given initial state), b (nb), and beta (1, only
              with a peak cost; not Newmark's beta)
    minimize  psi_0 = integral (trapezoidal at the nodes) + terminal + beta
    subject   force bounds on c, boundary conditions on the integrated end states (a given initial
              state is not a constraint: the integration imposes it), design constraints
              (Eq. 2.2.2), point-wise constraints at every grid point (Eq. 2.2.3-2.2.8),
              -beta <= r(t_j) <= beta (min-max)

Forces as design (the report's motion prediction, Section 2.1: the forces "will also need to be
discretized and treated as optimization variables"): u(t) is piecewise linear on a control grid of M
points (:mod:`~dynopt_lite.formulations.control_grid`; option ``control_points``, default None: the
transcription grid itself, M = K, where the control values are the nodal forces of the simultaneous
formulations and both pose the same discrete problem). A problem without ``initial_state`` (a
periodic gait) has the initial state x_0 = (q_0, qd_0) as variables: single shooting.

Section 4.2: gradients of every function by design sensitivity analysis of the discrete Newmark
recursion, ``gradient="direct"`` (one recursion per variable of theta), ``"adjoint"`` (one per
function) or ``"auto"`` (default: the one with fewer recursions). They and the numeric response are
the mixin :class:`~dynopt_lite.formulations.conventional_numeric.NestedNumerics` of the class.

Decision vector z (blocks in this order): controls c (nu, M) | initial_state x_0 (2 n, without a
given initial state) | design b (nb) | peak beta (1, with a peak cost; ``stats["peak_index"]``).
The constraint Jacobian dg/dz is dense (n_g x nz; ``stats["jac_nnz"]`` counts all its entries).
Constraint vector g: as in formulations/base.py without the formulation defects (and without the
initial-state group). A problem whose equality rows outnumber the variables z is refused before any
solve (:meth:`Conventional.make_nlp`).

Conditioning. Single shooting carries every perturbation of theta through the whole horizon: on an
open-loop unstable system (the arm: real eigenvalues near 20 1/s) the sensitivities of the final
state to the early forces grow like exp(20 T), and the nested NLP is ill-conditioned where the
simultaneous one is not (lesson 12 shows what happens).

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
from ..problem import Problem
from ..validation import check_choice, check_finite_scalar
from . import first_order
from .base import Transcription
from .control_grid import check_control_points, control_times, interpolation_matrix
from .conventional_nlp import ConventionalNLP
from .conventional_numeric import NestedNumerics
from .interpolation import cubic_hermite
from .nodal import NodalFunctions
from .recursion import newton_steps_needed, symbolic_recursion
from .sensitivity import GRADIENT_METHODS, design_gradients, newmark_response

#: sqpmethod's QP solver here: the QP is dense (nz variables, every grid-point row), which CasADi's
#: interior-point ipqp handles far faster than qrqp's active set (benchmarks/README.md)
SQP_QP_DEFAULTS = {
    "qpsol": "ipqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
}
#: SLSQP defaults: the few variables allow a tight tolerance
SLSQP_DEFAULTS = {"maxiter": 500, "ftol": 1e-12}
#: IPOPT on the MX path (forces or a free initial state as variables): the exact Hessian of the
#: dense nested Lagrangian through every step of the recursion costs memory and time that grow with
#: the variables times the grid; a limited-memory (L-BFGS) Hessian needs first derivatives only
MX_IPOPT_DEFAULTS = {"ipopt.hessian_approximation": "limited-memory"}
#: the solver defaults of this formulation, by (backend, solver)
SOLVER_DEFAULTS = {("casadi", "sqpmethod"): SQP_QP_DEFAULTS, ("scipy", "slsqp"): SLSQP_DEFAULTS}

__all__ = ["Conventional", "ConventionalNLP", "design_gradients", "newmark_response"]


class Conventional(NestedNumerics, Transcription):
    """The nested problem on a grid, and the formulation's registry entry (see
    :mod:`dynopt_lite.formulations`): values and gradients of the cost and constraints in
    z = (c, x_0, b, beta).

    Parameters
    ----------
    problem : Problem
        Needs at least one variable for solving: a design variable, a force, or a free initial
        state (a problem without any still simulates).
    nodes : int or array
        Grid points N + 1, or the node times (s).
    gradient : {"auto", "direct", "adjoint"}
        Design sensitivity analysis of the SciPy path ("auto": the one with fewer recursions).
    beta, gamma : float
        Newmark parameters (0 <= beta <= 1/2, 0 <= gamma <= 1).
    newton_tol, newton_max_iter : float, int
        Newton's method on each step of the numeric integration (see
        :func:`~dynopt_lite.formulations.time_stepping.integrate_newmark`).
    newton_steps : "auto" or int
        Newton steps per time step in the symbolic (CasADi) recursion (see the module docstring).
    control_points : int >= 2 or None
        Points M of the forces' control grid (uniform in time; piecewise linear forces). None
        (default): the transcription grid, M = ``nodes`` (the forces' nodal values are the
        variables, as in the simultaneous formulations).
    """

    name = "conventional"
    order = 2
    #: no exact Lagrangian Hessian on the SciPy path (the DSA gives first derivatives)
    exact_hessian = False
    #: in general only a design starts it (a trajectory starts its forces and free initial state:
    #: :meth:`takes_trajectory`)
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
        control_points: int | None = None,
    ):
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
        first_order.refuse(self.name, problem)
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
        self.control_points = check_control_points(control_points)
        self.free_initial_state = problem.initial_state is None
        # the functions of the nodal values (forces included): the problem without its initial-state
        # group (the integration imposes it)
        self.functions = NodalFunctions(problem.replace(initial_state=None), nodes, forces=True)
        super().__init__(problem, nodes)
        self.nz = self.layout.size
        self.lbz, self.ubz = self.layout.lower(), self.layout.upper()
        self.lbg, self.ubg = self.constraint_bounds()
        self.n_g = self.lbg.size
        #: variables theta the response depends on: every block before the peak bound
        self.n_theta = self.layout.blocks["peak"].start if self.has_peak else self.nz
        self.init_numerics()
        self._symbolic = (None, None, None)
        self.path_stats = {}

    # -- the Transcription: no trajectory blocks and no defects; node values of the recursion --------
    def declare(self):
        """The control values (forces on the control grid) and a free initial state; the design
        (and beta) are added by the base class."""
        self.control_t = control_times(self.t, self.control_points) if self.nu else np.zeros(0)
        self.W = interpolation_matrix(self.t, self.control_t) if self.nu else np.zeros((self.nodes, 0))
        self.force_block(self.control_t.size, name="controls")
        if self.free_initial_state:
            self.layout.add("initial_state", 2 * self.n, 1)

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
        """(q, qd, qdd, u) of the converged Newmark response at z."""
        response = self._response_at(z)
        return response.q, response.qd, response.qdd, response.u

    def nodal_forces(self, z):
        """u at the grid points (nu, K): C W^T from the control values of z (None without forces)."""
        if not self.nu:
            return None
        C = self.layout.view(z, "controls")
        return C @ (ca.DM(self.W.T) if xp.is_symbolic(z) else self.W.T)

    def initial_state_of(self, z):
        """(q_0, qd_0) of z: the problem's given initial state, or the block ``initial_state``."""
        if not self.free_initial_state:
            return self.problem.initial_state
        x0 = self.layout.view(z, "initial_state")
        return x0[: self.n, 0], x0[self.n :, 0]

    @classmethod
    def takes_trajectory(cls, problem) -> bool:
        """A trajectory starts the forces (its u at the control times) and a free initial state (its
        state at t = 0): problems with forces or without a given initial state."""
        return bool(problem.model.nu) or problem.initial_state is None

    def initial_guess(self, trajectory, design):
        """z at ``design``, the control values and a free initial state from ``trajectory`` (a callable
        t -> (q, qd, qdd, u); None: the problem's ``force_start`` and a zero initial state)."""
        z = self.start(design, evaluate_peak=False)
        if trajectory is not None:
            q, qd, _, u = trajectory(self.control_t if self.nu else self.t[:1])
            if self.nu and u is not None:
                block = self.layout.blocks["controls"]
                z[block.slice] = np.clip(np.ravel(np.asarray(u, dtype=float), order="F"), block.lower, block.upper)
            if self.free_initial_state:
                q0, qd0, _, _ = trajectory(self.t[:1])
                z[self.layout.blocks["initial_state"].slice] = np.concatenate([np.ravel(q0), np.ravel(qd0)])
        return self._with_peak(z)

    def interpolant(self, z):
        """Cubic Hermite through the nodal response (qdd and u linear)."""
        return cubic_hermite(self.t, *self.numeric_node_values(z))

    # -- the registry entry (see dynopt_lite.formulations) -------------------------------------------
    @classmethod
    def applies_to(cls, problem) -> bool:
        """Problems with something to optimize: a design variable, a force or a free initial state."""
        return bool(problem.design_names) or cls.takes_trajectory(problem)

    @classmethod
    def solver_defaults(cls, backend: str, solver: str) -> dict:
        """sqpmethod: the QP solver ipqp (:data:`SQP_QP_DEFAULTS`); SLSQP: :data:`SLSQP_DEFAULTS`."""
        defaults = SOLVER_DEFAULTS.get((backend, solver), {})
        return {key: dict(value) if isinstance(value, dict) else value for key, value in defaults.items()}

    def built_solver_defaults(self, backend: str, solver: str) -> dict:
        """:meth:`solver_defaults`, and on the MX path (:attr:`symbol_type`) IPOPT with a
        limited-memory Hessian (:data:`MX_IPOPT_DEFAULTS`)."""
        defaults = self.solver_defaults(backend, solver)
        if self.symbol_type is ca.MX and (backend, solver) == ("casadi", "ipopt"):
            defaults.update(MX_IPOPT_DEFAULTS)
        return defaults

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

    def equality_rows(self) -> int:
        """Constraint rows with equal bounds (boundary conditions, equations among the design)."""
        return int(np.sum(self.lbg == self.ubg))

    def make_nlp(self, z0, scaling: bool = True, parameters=()) -> ConventionalNLP:
        """The NLP-like object the solvers run on. Refused (ValueError) without variables, with NLP
        ``parameters`` (the model parameters are numbers here), and when the equality rows outnumber
        the variables (no solver can satisfy them all in general)."""
        if tuple(parameters):
            raise ValueError(
                "the conventional formulation keeps the model parameters numeric: NLP parameters "
                f"{tuple(parameters)!r} do not apply; re-solve with a new problem instead"
            )
        if not self.n_theta:
            raise ValueError(
                f"the conventional formulation optimizes design variables, forces or a free initial "
                f"state, and problem {self.problem.name!r} has none; use newmark_response to simulate it"
            )
        equalities = self.equality_rows()
        if equalities > self.nz:
            groups = ", ".join(
                f"{g.name} ({int(np.sum(g.lower == g.upper))})" for g in self.groups if np.any(g.lower == g.upper)
            )
            raise ValueError(
                f"the conventional formulation of problem {self.problem.name!r} has {equalities} equality "
                f"rows ({groups}) but only {self.nz} variables (design {self.nb}, control values "
                f"{self.nu * self.control_t.size}, free initial state {2 * self.n * self.free_initial_state}, "
                f"peak {int(self.has_peak)}): the problem is overconstrained; give fewer conditions, "
                "more design variables, or forces on a finer control grid (control_points)"
            )
        return ConventionalNLP(self, z0, scaling)

    def solution_stats(self) -> dict:
        """Simulations and gradient evaluations so far, the Newmark parameters, the control grid's
        points, and the path's setting (``gradient`` on the SciPy path, ``newton_steps`` on the CasADi
        path)."""
        return {
            "simulations": self.counts["simulations"],
            "gradient_evaluations": self.counts["gradients"],
            "newmark": {"beta": self.beta, "gamma": self.gamma},
            "control_points": int(self.control_t.size),
            **self.path_stats,
        }

    def jacobian_structure(self):
        """The dense pattern of dg/dz and its labelled row groups and column blocks."""
        return sp.csr_matrix(np.ones((self.n_g, self.nz), dtype=bool)), self.jacobian_blocks()

    # -- the recursion, symbolically (CasADi path; numerically: NestedNumerics) --------------------
    def newton_steps(self) -> int:
        """Newton steps per time step in the symbolic recursion: the ``newton_steps`` option, or with
        "auto" 1 when R is affine in (q, qd, qdd) and 4 otherwise (:func:`~.recursion.newton_steps_needed`)."""
        if self.newton_steps_setting != "auto":
            return self.newton_steps_setting
        return newton_steps_needed(self.problem, self.t, self.functions.fixed_forces())

    @property
    def symbol_type(self):
        """The CasADi symbol of the CasADi path: SX (the recursion inlined, an expression graph that
        AD differentiates fast) for a design alone; MX (each step a call of a small SX Function) with
        control values or a free initial state, whose many variables would make the inlined graph's
        dense Jacobian and Hessian grow with their number times the grid."""
        return ca.MX if self.n_theta > self.nb else ca.SX

    def symbolic(self, z, newton_steps: int):
        """(cost, g) as CasADi expressions of the decision vector z (SX or MX): the functions of the
        recursion's node values, Newmark built step by step with ``newton_steps`` Newton steps per
        step. On MX the functions of the nodal values are one SX Function called on them."""
        self._symbolic = (None, None, newton_steps)
        if isinstance(z, ca.MX):
            q, qd, qdd, u = self._symbolic_node_values(z)
            blocks = self.layout.blocks
            w = [ca.vec(q), ca.vec(qd), ca.vec(qdd)] + ([ca.vec(u)] if self.nu else [])
            w.append(z[blocks["design"].slice])
            if self.has_peak:
                w.append(z[blocks["peak"].slice])
            return self._nodal_function()(ca.vertcat(*w))
        cost_terms, g = self.evaluate(z)
        return ca.sum1(cost_terms), g

    def _nodal_function(self) -> ca.Function:
        """(cost, g) of the nodal values w as one SX Function."""
        w = ca.SX.sym("w", self.functions.layout.size)
        cost_terms, g = self.functions.evaluate(w)
        return ca.Function("nodal_functions", [w], [ca.sum1(cost_terms), g])

    def _symbolic_node_values(self, z):
        """The recursion's node values at the symbolic z, built once per z."""
        if self._symbolic[0] is not z:
            steps = self._symbolic[2] if self._symbolic[2] is not None else self.newton_steps()
            self._symbolic = (z, self._recursion(z, steps), steps)
        return self._symbolic[1]

    def _recursion(self, z, newton_steps: int):
        """(q, qd, qdd, u) blocks (n, K) of the symbolic Newmark recursion at the SX z."""
        initial = None
        if self.free_initial_state:
            initial = self.initial_state_of(z)
        return symbolic_recursion(
            self.problem,
            self.t,
            self.h,
            self.nodal_forces(z),
            self.nz,
            z,
            newton_steps,
            self.beta,
            self.gamma,
            design_start=self.layout.blocks["design"].start,
            initial_state=initial,
        )
