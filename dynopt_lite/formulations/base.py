"""What every simultaneous formulation shares: the decision-vector layout, the grid, and the
assembly of the NLP from the formulation's three ingredients.

Each formulation says
(1) how the trajectory is represented by variables            -> :meth:`Transcription.declare`
(2) where the equations of motion are imposed, and what extra
    relations tie the variables together                      -> :meth:`Transcription.defects`
(3) what q, qd, qdd, u are at the N + 1 grid points            -> :meth:`Transcription.node_values`

and this base class adds, identically for every formulation (so they compare like for like):
boundary conditions on the grid's end states, time-independent design constraints, point-wise
constraints at the grid points (the interior ones only for ``PathConstraint(ends=False)``), the min-max
bound ``-beta <= r(t_j) <= beta`` at the grid points, and the cost (integral by the formulation's
quadrature, terminal term, beta). First-order states of the model are discretized by the rule the
formulation names in ``state_rule`` (:mod:`.first_order`).

Decision vector z (blocks in this order; each block flattened column by column):
    formulation blocks (see each module) | design b (nb) | beta (1, only with a peak cost) |
    T (1, only with a free horizon)

Free final time: with ``problem.free_horizon`` the grid is the normalized one, s in [0, 1], and the
formulation is built on the reference times t_ref = T_0 s (T_0 the horizon's start), so every fixed
stencil, row time and guess is numeric. The variable T enters through the one ratio r = T / T_0:
the model sees t = r t_ref, a formulation's interval relations use the widths r h_ref, so they are
written on the reference widths for the velocities r qd and accelerations r^2 qdd (every relation is
homogeneous in h: a step h qd is (r h_ref) qd = h_ref (r qd)), difference and basis stencils divide
by r and r^2, and integrals scale by r (:meth:`Transcription.time_scaled`, :meth:`Transcription.times`).
The fixed-horizon layout is a prefix of the free one, so a Solution is post-processed on the
fixed-horizon problem at the optimal T (:meth:`Transcription.at_optimal_horizon`).
Constraint vector g: the formulation's defects | boundary conditions | design constraints |
    point-wise constraints (row-major in time) | peak bounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import xp
from ..problem import Problem, Response
from ..validation import node_times
from . import first_order


@dataclass
class Block:
    """A named part of the decision vector: a (rows, cols) array flattened column by column."""

    name: str
    rows: int
    cols: int
    start: int
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


@dataclass
class ConstraintGroup:
    """A named group of constraint rows with bounds and the time of each row (None: not timed)."""

    name: str
    start: int
    size: int
    lower: np.ndarray
    upper: np.ndarray
    times: np.ndarray | None
    kind: str

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class Layout:
    """Ordered named blocks of the decision vector."""

    def __init__(self):
        self.blocks: dict[str, Block] = {}
        self.size = 0

    def add(self, name: str, rows: int, cols: int, lower=-np.inf, upper=np.inf) -> Block:
        lower = (
            np.broadcast_to(np.asarray(lower, dtype=float).reshape(-1, 1) if np.ndim(lower) else lower, (rows, cols))
            .ravel(order="F")
            .copy()
        )
        upper = (
            np.broadcast_to(np.asarray(upper, dtype=float).reshape(-1, 1) if np.ndim(upper) else upper, (rows, cols))
            .ravel(order="F")
            .copy()
        )
        block = Block(name, rows, cols, self.size, lower, upper)
        self.blocks[name] = block
        self.size += block.size
        return block

    def view(self, z, name: str):
        """Block ``name`` of z as a (rows, cols) array (NumPy or CasADi)."""
        b = self.blocks[name]
        return xp.reshape(z[b.start : b.start + b.size], b.rows, b.cols)

    def pack(self, values: dict) -> np.ndarray:
        """Flat numeric vector from a dict of blocks (missing blocks: zeros)."""
        z = np.zeros(self.size)
        for name, b in self.blocks.items():
            if name in values:
                v = np.asarray(values[name], dtype=float)
                if v.shape != (b.rows, b.cols):
                    v = v.reshape(b.rows, b.cols) if v.size == b.size else np.broadcast_to(v, (b.rows, b.cols))
                z[b.slice] = np.ravel(v, order="F")
        return z

    def unpack(self, z) -> dict:
        return {
            name: np.reshape(np.asarray(z)[b.slice], (b.rows, b.cols), order="F") for name, b in self.blocks.items()
        }

    def lower(self) -> np.ndarray:
        return np.concatenate([b.lower for b in self.blocks.values()]) if self.blocks else np.zeros(0)

    def upper(self) -> np.ndarray:
        return np.concatenate([b.upper for b in self.blocks.values()]) if self.blocks else np.zeros(0)


class Transcription:
    """Base of every formulation (the simultaneous ones; the nested one with no blocks and no defects
    of its own), and their registry entry
    (see :mod:`dynopt_lite.formulations`).

    Parameters
    ----------
    problem : Problem
    nodes : int or array
        Number of grid points N + 1 (N uniform intervals on [0, T]), or the grid itself: increasing
        times t_0 = 0 < ... < t_N = T, s (:func:`~dynopt_lite.validation.node_times`); with a free
        horizon, increasing fractions s_0 = 0 < ... < s_N = 1 of T.

    Attributes
    ----------
    t : ndarray (N + 1,)
        The node times, s (with a free horizon the reference times T_0 s; :meth:`times` gives T s).
    h : ndarray (N,)
        The interval widths h_k = t_{k+1} - t_k, s (every formulation works on them, so uniform and
        non-uniform grids take one code path).
    """

    name = "base"
    #: expected order of the displacement error at the grid points
    order = None
    min_nodes = 3
    #: the SciPy path gets exact Lagrangian Hessians (derivatives of the traced code)
    exact_hessian = True
    #: a trajectory (a callable t -> (q, qd, qdd, u)) can start the formulation
    trajectory_guess = True
    #: the state is a variable and the equations of motion are defect rows (a square system when
    #: the design and forces are held: simulation by optimization)
    simultaneous = True
    #: the formulation whose one-step map is this one's stability (None: its own)
    step_map_formulation = None
    #: largest h omega_max that resolves the model's fastest mode: four grid points per period,
    #: omega h <= 2 pi / 4, unless a formulation says otherwise (more points per interval, or a
    #: stability limit)
    resolution_limit = np.pi / 2
    #: bytes per scalar variable or constraint row of the traced NLP and the solver, per backend
    #: (measured: see :mod:`dynopt_lite.gridcheck`)
    memory_per_grid_scalar: ClassVar[dict[str, float]] = {"casadi": 3500.0, "scipy": 13000.0}
    #: the discretization of first-order states (:data:`.first_order.RULES`), of the formulation's order
    state_rule = "trapezoidal"

    def __init__(self, problem: Problem, nodes: int):
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
        self.problem = problem
        self.model = problem.model
        self.T = problem.horizon
        self.free_horizon = problem.free_horizon
        if self.free_horizon is not None:
            if not self.simultaneous:
                raise ValueError(
                    f"formulation {self.name!r} takes a fixed horizon only (a number, s); a free horizon "
                    f"(FreeHorizon) needs a simultaneous formulation: tr, hs, cd, newmark, hermite, spline"
                )
            self.t = self.T * node_times(nodes, 1.0, self.min_nodes)
            self.t[-1] = self.T
        else:
            self.t = node_times(nodes, self.T, self.min_nodes)
        self.nodes = self.t.size
        self.N = self.nodes - 1
        self.h = np.diff(self.t)
        self.n, self.nu, self.nb = self.model.n, self.model.nu, len(problem.design)
        self.layout = Layout()
        self.declare()
        lb, ub = problem.design_bounds()
        self.layout.add("design", self.nb, 1, lb, ub)
        self.has_peak = problem.cost is not None and problem.cost.peak is not None
        if self.has_peak:
            self.layout.add("peak", 1, 1, 0.0, np.inf)
        if self.free_horizon is not None:
            self.layout.add("horizon", 1, 1, self.free_horizon.lower, self.free_horizon.upper)
        self.groups = self._constraint_groups()

    # -- free final time (see the module docstring) ------------------------------------------------
    def horizon_value(self, z):
        """T, s: the number (fixed horizon) or the entry of the block "horizon" of z (free)."""
        if self.free_horizon is None:
            return self.T
        return z[self.layout.blocks["horizon"].start]

    def time_scaled(self, value, z, power: int = 1):
        """``value`` times r^power, r = T / T_0 (``value`` itself with a fixed horizon)."""
        if self.free_horizon is None or power == 0:
            return value
        return value * (self.horizon_value(z) / self.T) ** power

    def times(self, z, t=None):
        """The times t = r t_ref (s) the model sees at the reference times ``t`` (default the grid)."""
        t = self.t if t is None else t
        if self.free_horizon is None:
            return t
        ratio = self.horizon_value(z) / self.T
        return xp.constant(t, ratio) * ratio  # a row (1, K) when T is a symbol

    def at_optimal_horizon(self, z, **options):
        """The same formulation (built with ``options``) on the fixed-horizon problem at the T of z
        (itself with a fixed horizon): the discrete problem with T held, whose layout is a prefix of
        this one's, so its node values and interpolant read the same z."""
        if self.free_horizon is None:
            return self
        T = float(np.real(z[self.layout.blocks["horizon"].start]))
        times = self.t * (T / self.T)
        times[-1] = T
        return type(self)(self.problem.at_horizon(T), times, **options)

    # -- the registry entry (see dynopt_lite.formulations) -------------------------------------------
    @classmethod
    def applies_to(cls, problem) -> bool:
        """Every simultaneous formulation applies to every problem."""
        return True

    @classmethod
    def takes_trajectory(cls, problem) -> bool:
        """A trajectory (``initial_guess``) can start this formulation on ``problem``."""
        return cls.trajectory_guess

    @classmethod
    def solver_defaults(cls, backend: str, solver: str) -> dict:
        """Solver option defaults of this formulation (none: the backends' own)."""
        return {}

    @classmethod
    def grid_size(cls, problem, nodes: int, **options) -> float:
        """Scalar variables plus constraint rows of the NLP on ``nodes`` grid points, extrapolated
        linearly from two small builds (nothing of the size of the grid is allocated)."""
        small = [cls(problem, k, **options) for k in (cls.min_nodes + 2, cls.min_nodes + 6)]
        sizes = [t.layout.size + t.n_constraints for t in small]
        per_node = (sizes[1] - sizes[0]) / 4
        return sizes[0] + per_node * (nodes - small[0].nodes)

    @classmethod
    def stored_interpolant(cls, solution, problem):
        """The interpolant of a stored Solution, rebuilt from its decision vector (None without the
        problem or the vector)."""
        if problem is None or solution.z is None:
            return None
        return cls(problem, np.asarray(solution.t, dtype=float), **solution.formulation_options).interpolant(solution.z)

    def solution_interpolant(self, z):
        """:meth:`interpolant`, with the first-order states attached when the model has them
        (:func:`.first_order.with_states`): what a Solution holds."""
        return first_order.with_states(self, z, self.interpolant(z))

    def built_solver_defaults(self, backend: str, solver: str) -> dict:
        """Solver option defaults of this formulation built on its problem and grid (the entry's
        :meth:`solver_defaults`, unless a formulation's build asks for more)."""
        return self.solver_defaults(backend, solver)

    def make_nlp(self, z0, scaling: bool = True, parameters=()):
        """The scaled NLP (:class:`dynopt_lite.nlp.NLP`) the backends solve, with the model
        parameters ``parameters`` kept symbolic (NLP parameters)."""
        from ..nlp import NLP

        return NLP(self, z0, scaling=scaling, parameters=parameters)

    def solution_stats(self) -> dict:
        """Formulation-specific entries of ``Solution.stats`` (none here)."""
        return {}

    def jacobian_structure(self):
        """``(pattern, (row_groups, column_blocks))``: the NLP's constraint Jacobian pattern at the
        starting design and :meth:`jacobian_blocks`."""
        from ..nlp import NLP

        nlp = NLP(self, self.layout.pack(self._start_blocks()), scaling=False)
        return nlp.constraint_jacobian_pattern(), self.jacobian_blocks()

    # -- to be provided by each formulation ---------------------------------------------------
    def declare(self) -> None:
        """Add the formulation's blocks to ``self.layout``."""
        raise NotImplementedError

    def node_values(self, z, p):
        """(q, qd, qdd, u) at the N + 1 grid points, blocks (n, N+1) (u: (nu, N+1) or None)."""
        raise NotImplementedError

    def defects(self, z, p) -> list[tuple[str, object, np.ndarray]]:
        """Equality constraints of the formulation: (group name, flat vector, times of its rows)."""
        raise NotImplementedError

    def imposed_boundary_conditions(self) -> list:
        """The boundary conditions imposed as constraint rows: all of the problem's (initial and final
        state included), unless a formulation imposes some otherwise."""
        return self.problem.all_boundary_conditions

    def trajectory_variables(self, trajectory) -> dict:
        """Formulation blocks that represent ``trajectory`` (a callable t -> (q, qd, qdd, u)).

        Default: the blocks named q, qd, qdd and u take the trajectory's values at the grid points
        (:meth:`Layout.pack` ignores the names a formulation does not declare); formulations with
        other blocks extend this."""
        return dict(zip(("q", "qd", "qdd", "u"), trajectory(self.t)))

    def interpolant(self, z):
        """Callable t -> (q, qd, qdd, u) (NumPy blocks), consistent with the formulation."""
        raise NotImplementedError

    def integral_terms(self, z, p, fn):
        """Quadrature of ``fn(response)`` over [0, T] as a vector of weighted terms (their sum is the
        integral). Default: trapezoidal rule at the grid points."""
        q, qd, qdd, u = self.node_values(z, p)
        values = fn(Response(self.times(z), q, qd, qdd, u, p, first_order.states(self, z)))
        return self.time_scaled(xp.flatten(values * xp.constant(self.trapezoid_weights(), values)), z)

    def trapezoid_weights(self) -> np.ndarray:
        """Weights (N + 1,) of the trapezoidal rule on the grid: h_0 / 2, (h_{j-1} + h_j) / 2, h_{N-1} / 2."""
        weights = np.zeros(self.nodes)
        weights[:-1] += self.h / 2
        weights[1:] += self.h / 2
        return weights

    # -- shared machinery ------------------------------------------------------------------
    def equations_of_motion(self, t, q, qd, qdd, u, p, name: str = "eom", x=None):
        """The defect group ``name``: the residual R(t, q, qd, qdd, u; p) = 0 (with the first-order
        states ``x`` of a model that has them) at the points ``t``, flattened point by point, with the
        time of each row (None where a free horizon makes ``t`` a CasADi symbol: a symbolic evaluation's
        row times are never read, and NumPy on a CasADi value warns)."""
        times = None if xp.is_symbolic(t) else np.repeat(t, self.n)
        return name, xp.flatten(self.model.equations(t, q, qd, qdd, u, p, x)), times

    def force_block(self, cols: int, name: str = "u") -> None:
        """Declare a force block (nu, cols) with the problem's force bounds (nothing if nu = 0)."""
        if self.nu:
            lower, upper = self.problem.force_bounds
            self.layout.add(name, self.nu, cols, lower, upper)

    def forces(self, z, name: str = "u"):
        return self.layout.view(z, name) if self.nu else None

    #: parameter name -> CasADi symbol while an NLP with symbolic parameters is traced (else None)
    symbolic_parameters = None

    def design_values(self, z) -> dict:
        """The model's parameter mapping with the design variables taken from z (and, while an NLP
        with parameters is being traced, those parameters as symbols)."""
        b = self.layout.blocks["design"]
        values = self.problem.parameters([z[b.start + i] for i in range(self.nb)])
        if self.free_horizon is not None and "horizon" not in self.model.parameters:
            values["horizon"] = self.horizon_value(z)
        if self.symbolic_parameters:
            values.update(self.symbolic_parameters)
        return values

    def numeric_node_values(self, z):
        """(q, qd, qdd, u) at the grid points as real NumPy arrays (u None without forces)."""
        values = self.node_values(np.asarray(z, dtype=float), self.design_values(z))
        return tuple(np.real(np.asarray(v)) if v is not None else None for v in values)

    def evaluate(self, z):
        """(cost terms, g) at the decision vector z (NumPy or CasADi); the cost is sum(cost terms)."""
        problem, p = self.problem, self.design_values(z)
        parts = [vec for _, vec, _ in self.defects(z, p)]
        q, qd, qdd, u = self.node_values(z, p)
        x = first_order.states(self, z)
        response = Response(self.times(z), q, qd, qdd, u, p, x)
        x_ends = (None, None) if x is None else (x[:, 0], x[:, -1])
        start, end = (q[:, 0], qd[:, 0], x_ends[0]), (q[:, -1], qd[:, -1], x_ends[1])
        for bc in self.imposed_boundary_conditions():
            parts.append(xp.concat([bc.evaluate(start, end, p)]))
        for dc in problem.design_constraints:
            parts.append(xp.concat(list(dc.fn(p))))
        for pc in problem.path_constraints:
            block = _as_block(pc.fn(response))
            imposed = pc.imposed(self.t, self.T)
            if not imposed.all():  # ends=False: the interior points only
                block = block[:, np.flatnonzero(imposed).tolist()]
            parts.append(xp.flatten(block))
        cost_terms = []
        if problem.cost is not None:
            cost = problem.cost
            if cost.peak is not None:
                beta = self.layout.view(z, "peak")[0, 0]
                r = _as_block(cost.peak(response))
                parts.append(xp.flatten(xp.vstack([r - beta, r + beta])))
                cost_terms.append(xp.concat([beta]))
            if cost.integral is not None:
                cost_terms.append(self.integral_terms(z, p, cost.integral))
            if cost.terminal is not None:
                cost_terms.append(xp.concat([cost.terminal(q[:, -1], qd[:, -1], p)]))
            if cost.time:
                cost_terms.append(xp.concat([cost.time * self.horizon_value(z)]))
        if not cost_terms:
            cost_terms.append(xp.concat([0.0 * z[0]]))
        return xp.concat(cost_terms), xp.concat(parts)

    def _start_blocks(self) -> dict:
        """The blocks of a structural evaluation: the starting design (and T_0 with a free horizon)."""
        return {"design": self.problem.design_start(), "horizon": self.T}

    def _constraint_groups(self) -> list[ConstraintGroup]:
        """Group names, sizes, bounds and row times, found by one numeric evaluation."""
        problem = self.problem
        z = self.layout.pack(self._start_blocks())
        p = self.design_values(z)
        groups, start = [], 0

        def add(name, size, lower, upper, times, kind):
            nonlocal start
            groups.append(
                ConstraintGroup(
                    name,
                    start,
                    size,
                    np.broadcast_to(lower, (size,)).astype(float),
                    np.broadcast_to(upper, (size,)).astype(float),
                    times,
                    kind,
                )
            )
            start += size

        for name, vec, times in self.defects(z, p):
            add(name, np.size(vec), 0.0, 0.0, times, "dynamics")
        for bc in self.imposed_boundary_conditions():
            add(bc.name, bc.size, bc.lower, bc.upper, None, "boundary")
        for dc in problem.design_constraints:
            add(dc.name, dc.size, dc.lower, dc.upper, None, "design")
        for pc in problem.path_constraints:
            times = self.t[pc.imposed(self.t, self.T)]
            lower = np.tile(np.broadcast_to(pc.lower, (pc.size,)), times.size)
            upper = np.tile(np.broadcast_to(pc.upper, (pc.size,)), times.size)
            add(pc.name, pc.size * times.size, lower, upper, np.repeat(times, pc.size), "path")
        if self.has_peak:
            lower = np.tile([-np.inf, 0.0], self.nodes)
            upper = np.tile([0.0, np.inf], self.nodes)
            add(problem.cost.peak_name, 2 * self.nodes, lower, upper, np.repeat(self.t, 2), "peak")
        self.n_constraints = start
        return groups

    def constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.concatenate([g.lower for g in self.groups] + [np.zeros(0)]),
            np.concatenate([g.upper for g in self.groups] + [np.zeros(0)]),
        )

    def initial_guess(self, trajectory, design, horizon: float | None = None) -> np.ndarray:
        """Decision vector representing ``trajectory`` with design ``design`` (and, with a free
        horizon, T = ``horizon`` when given, else its start: the trajectory is then read at the
        times ``horizon`` s)."""
        if self.free_horizon is not None and horizon is not None and trajectory is not None:
            horizon = float(np.clip(horizon, self.free_horizon.lower, self.free_horizon.upper))
            ratio, read = horizon / self.T, trajectory

            def trajectory(t):
                return read(np.asarray(t, dtype=float) * ratio)

        else:
            horizon = self.T
        values = self.trajectory_variables(trajectory)
        values.update(first_order.guess(self, trajectory))
        values["design"] = np.asarray(design, dtype=float)
        values["horizon"] = horizon
        z = self.layout.pack(values)
        if self.has_peak:
            p = self.design_values(z)
            q, qd, qdd, u = self.node_values(z, p)
            r = np.asarray(self.problem.cost.peak(Response(self.t, q, qd, qdd, u, p, first_order.states(self, z))))
            z[self.layout.blocks["peak"].slice] = np.max(np.abs(r))
        return z

    def jacobian_blocks(self):
        """Labelled row groups and column blocks, for sparsity plots: (rows, cols) lists of
        (name, start, stop); empty groups and blocks are left out."""
        rows = [(g.name, g.start, g.start + g.size) for g in self.groups if g.size]
        cols = [(b.name, b.start, b.start + b.size) for b in self.layout.blocks.values() if b.size]
        return rows, cols

    def constraint_values(self, z) -> dict:
        """The constraint vector at a numeric z, split by group: name -> array (peak rows as
        (K, 2): r - beta and r + beta at each grid point; path groups as (K, m), K the grid points
        where the group is imposed: K - 2 without the ends, see :class:`~dynopt_lite.problem.PathConstraint`)."""
        _, g = self.evaluate(np.asarray(z, dtype=float))
        g = np.real(np.asarray(g)).ravel()
        out = {}
        for group in self.groups:
            values = g[group.slice]
            if group.kind == "peak":
                values = values.reshape(-1, 2)
            elif group.kind == "path":
                values = values.reshape(np.unique(group.times).size, -1)
            out[group.name] = values
        return out

    def jacobian(self, z):
        """Sparse constraint Jacobian dg/dz at a numeric z (exact, by coloured complex steps)."""
        from ..nlp import NLP

        nlp = NLP(self, z, scaling=False)
        return nlp.numeric().jacobian_unscaled(np.asarray(z, dtype=float))[nlp.n_f :]


def _as_block(values):
    """A row (K,) or (1, K) or block (m, K) as a 2-D block."""
    if xp.is_symbolic(values):
        return values
    values = np.asarray(values)
    return values[None, :] if values.ndim == 1 else values
