"""The continuous dynamic response optimization problem (Wang & Arora, Section 2).

    find     design b (bounds), forces u(t) (bounds), trajectory q(t), first-order states x(t) (bounds)
    minimize J = integral_0^T L(t, q, qd, qdd, u, b) dt + Phi(q(T), qd(T), b) + max_t |r(t, ...)|
    subject  R(t, q, qd, qdd, u, b) = 0                          equations of motion (the model)
             x' = g(t, q, qd, x, u, b)                           first-order states (if the model has any)
             boundary conditions  e_lo <= e(q(0), qd(0), q(T), qd(T), b) <= e_hi
             time-independent     g_lo <= g(b) <= g_hi                       (Eq. 2.2.2)
             point-wise           c_lo <= c(t, q, qd, qdd, u, b) <= c_hi   for all t (Eq. 2.2.3-2.2.8)

The max term is handled with an artificial variable beta (minimize beta, -beta <= r(t_j) <= beta at
every grid point). Point-wise constraints are imposed at the grid points in every formulation (at the
interior ones only for a :class:`PathConstraint` with ``ends=False``).

User functions receive a :class:`Response` (times, trajectory blocks of shape (n, K), forces, the
parameter mapping ``p`` with design values, and the first-order states ``x`` (nx, K) of a model that
has them) and return a row (K,) or a block (m, K), written with :mod:`dynopt_lite.xp` so that they
also work on CasADi symbols.

First-order states are posed like the coordinates: their initial values are the third entry of
``initial_state`` = (q0, qd0, x0) (required whenever the initial state is fixed; an array (nx,) or a
mapping state name -> value), final values the optional third entry of ``final_state``, box bounds
``state_bounds`` = (lower, upper), and a boundary condition with ``states=True`` receives x(0) and
x(T) as well.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .models.base import Model
from .validation import check_array, check_bounds, check_finite_scalar


@dataclass
class Response:
    """Trajectory values at K time points (what user functions of a Problem receive)."""

    t: np.ndarray
    q: object
    qd: object
    qdd: object
    u: object
    p: Mapping
    x: object = None


@dataclass
class DesignVariable:
    """A model parameter chosen as design variable: bounds and starting value, SI units."""

    name: str
    lower: float
    upper: float
    start: float

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise TypeError(
                f"design variable name must be a str (a parameter name of the model); "
                f"got {type(self.name).__name__} {self.name!r}"
            )
        lower, upper = check_bounds(f"design variable {self.name}", self.lower, self.upper, ())
        self.lower, self.upper = float(lower), float(upper)
        self.start = check_finite_scalar(f"design variable {self.name} start", self.start)
        if not self.lower <= self.start <= self.upper:
            raise ValueError(
                f"design variable {self.name}: start {self.start} lies outside its bounds [{self.lower}, {self.upper}]"
            )


@dataclass
class FreeHorizon:
    """The final time T as a decision variable: bounds ``lower <= T <= upper`` and a ``start``, s.

    The formulations discretize on the normalized interval s in [0, 1] (the grid's fractions) with
    t = T s and interval widths h_k = T (s_{k+1} - s_k), so the solution's times are in seconds and its
    states in their own units. ``start`` defaults to the midpoint of finite bounds.
    """

    lower: float
    upper: float
    start: float | None = None

    def __post_init__(self):
        self.lower = check_finite_scalar("horizon lower", self.lower, positive=True)
        self.upper = float(self.upper)
        if np.isnan(self.upper) or self.upper <= self.lower:
            raise ValueError(
                f"horizon: bounds must satisfy 0 < lower < upper (s, upper may be inf); "
                f"got lower = {self.lower}, upper = {self.upper}"
            )
        if self.start is None:
            if not np.isfinite(self.upper):
                raise ValueError("horizon: give a start (s) for a free horizon whose upper bound is inf")
            self.start = 0.5 * (self.lower + self.upper)
        self.start = check_finite_scalar("horizon start", self.start, positive=True)
        if not self.lower <= self.start <= self.upper:
            raise ValueError(f"horizon: start {self.start} s lies outside its bounds [{self.lower}, {self.upper}] s")


@dataclass
class PathConstraint:
    """Point-wise constraint ``lower <= fn(response) <= upper`` at every grid point.

    Parameters
    ----------
    name : str
        Constraint-group name.
    fn : callable
        ``fn(response)`` returns a row (K,) or a block (m, K) for K time points.
    lower, upper : float or array (m,)
        Bounds (use -inf/inf for one-sided constraints).
    size : int
        m, rows per time point.
    ends : bool
        True (default): imposed at every grid point, t = 0 and t = T included. False: imposed at the
        interior points only, for a constraint that the boundary conditions already fix at the two
        ends (a foot on the ground at heel strike). Imposing it there too adds rows that are active
        and linearly dependent on the boundary rows, so the constraint Jacobian loses rank, which
        interior-point solvers tolerate badly. The re-simulation check (:func:`dynopt_lite.check_design`)
        leaves out the same two times.
    """

    name: str
    fn: Callable[[Response], object]
    lower: object = -np.inf
    upper: object = np.inf
    size: int = 1
    ends: bool = True

    def __post_init__(self):
        if not isinstance(self.ends, (bool, np.bool_)):
            raise TypeError(
                f"path constraint {self.name!r}: ends must be True (imposed at t = 0 and T too) or False "
                f"(interior points only); got {type(self.ends).__name__} {self.ends!r}"
            )
        self.ends = bool(self.ends)

    def imposed(self, times, horizon: float) -> np.ndarray:
        """Boolean mask of the ``times`` (s, on [0, horizon]) at which the constraint is imposed:
        all of them, or with ``ends`` False all but t = 0 and t = horizon."""
        times = np.asarray(times, dtype=float)
        if self.ends:
            return np.ones(times.shape, dtype=bool)
        return (times > 0.0) & (times < horizon)


@dataclass
class DesignConstraint:
    """Time-independent constraint ``lower <= fn(p) <= upper`` on the design (Eq. 2.2.2)."""

    name: str
    fn: Callable[[Mapping], Sequence]
    lower: object = -np.inf
    upper: object = np.inf
    size: int = 1


@dataclass
class BoundaryCondition:
    """``lower <= fn(q0, qd0, qT, qdT, p) <= upper`` (default: an equation, both bounds zero).

    ``fn`` receives the initial and final states as flat vectors (length n) and returns a list of
    scalars (or a flat vector) of length ``size``. Covers given initial or final values, final
    functions (an end-effector position), periodicity and periodicity through a map (an impact).
    With ``states=True`` it also receives the first-order states, ``fn(q0, qd0, qT, qdT, p, x0, xT)``
    (flat vectors of length nx).
    """

    name: str
    fn: Callable
    size: int
    lower: object = 0.0
    upper: object = 0.0
    states: bool = False

    def evaluate(self, start, end, p):
        """``fn`` at the states ``start`` = (q0, qd0, x0) and ``end`` = (qT, qdT, xT) (x entries only
        read with ``states=True``)."""
        if self.states:
            return self.fn(start[0], start[1], end[0], end[1], p, start[2], end[2])
        return self.fn(start[0], start[1], end[0], end[1], p)


@dataclass
class Cost:
    """Cost J = integral + terminal + peak (any may be None).

    integral : fn(response) -> row (K,), integrated over [0, T] with the formulation's quadrature
    terminal : fn(qT, qdT, p) -> scalar
    peak     : fn(response) -> row (K,); the term max_j |peak(t_j)| via an artificial variable
    peak_name : constraint-group name of the min-max bound (e.g. ``"peak_acceleration"``)
    time     : weight w of the final time, the term w T (cost units per s): ``Cost(time=1.0)`` is
               minimum time; with ``integral`` it trades time against effort. With a fixed horizon
               the term is a constant.
    """

    integral: Callable | None = None
    terminal: Callable | None = None
    peak: Callable | None = None
    peak_name: str = "peak"
    time: float = 0.0

    def __post_init__(self):
        self.time = check_finite_scalar("cost time (weight of T)", self.time)


@dataclass
class Problem:
    """A dynamic response optimization problem on a model.

    Parameters
    ----------
    model : Model
    horizon : float, FreeHorizon or (lower, start, upper)
        Final time T in s (> 0); the problem lives on [0, T]. A :class:`FreeHorizon` (or the triple
        (lower, start, upper), s) makes T a decision variable (free final time): then ``horizon`` holds
        the start and ``free_horizon`` the bounds; pass a solve's ``nodes`` as a number of points or
        as increasing fractions of T from 0 to 1. The model's residual then sees t = T s as a symbol,
        so its time-dependent terms must be written with :mod:`dynopt_lite.xp` (a table in time is
        refused). Only the simultaneous formulations take a free horizon.
    design : sequence of DesignVariable
        Parameters of the model that are optimization variables (empty: a pure simulation or
        optimal-control problem).
    force_bounds : (lower, upper), arrays of length nu
        Bounds of the discretized forces (only for models with forces).
    initial_state : (q0, qd0), (q0, qd0, x0) or None
        Shortcut for a boundary condition fixing the initial state; for a model with first-order
        states the third entry x0 (an array (nx,) or a mapping state name -> value) is required. For a
        model without coordinates (n = 0), q0 and qd0 may be None.
    final_state : (qT, qdT), (qT, qdT, xT) or None
        Shortcut fixing the final state (use None entries inside to leave a part free).
    state_bounds : (lower, upper), arrays of length nx, or None
        Bounds of the first-order states at every point where the formulation represents them.
    boundary_conditions, design_constraints, path_constraints : sequences
    cost : Cost or None
        None: a feasibility problem (with no design variables, a simulation).
    name : str
    """

    model: Model
    horizon: float
    design: Sequence[DesignVariable] = ()
    force_bounds: tuple | None = None
    initial_state: tuple | None = None
    final_state: tuple | None = None
    boundary_conditions: Sequence[BoundaryCondition] = ()
    design_constraints: Sequence[DesignConstraint] = ()
    path_constraints: Sequence[PathConstraint] = ()
    cost: Cost | None = None
    name: str = "problem"
    force_start: object = None
    state_bounds: tuple | None = None
    _bcs: list = field(default_factory=list, init=False, repr=False)
    free_horizon: FreeHorizon | None = field(default=None, init=False)

    def __post_init__(self):
        if not isinstance(self.model, Model):
            raise TypeError(f"model must be a dynopt_lite Model; got {type(self.model).__name__}")
        self.model.validate()
        self.free_horizon = _free_horizon(self.horizon)
        if self.free_horizon is not None:
            self.horizon = self.free_horizon.start
            _check_symbolic_time(self.model)
        self.horizon = check_finite_scalar("horizon T", self.horizon, positive=True)
        self.design = _sequence_of("design", self.design, DesignVariable)
        self.boundary_conditions = _sequence_of("boundary_conditions", self.boundary_conditions, BoundaryCondition)
        self.design_constraints = _sequence_of("design_constraints", self.design_constraints, DesignConstraint)
        self.path_constraints = _sequence_of("path_constraints", self.path_constraints, PathConstraint)
        names = [d.name for d in self.design]
        for d in self.design:
            if not isinstance(d, DesignVariable):
                raise TypeError(f"design entries must be DesignVariable; got {type(d).__name__}")
            if d.name not in self.model.parameters:
                raise ValueError(
                    f"design variable {d.name!r} is not a parameter of model "
                    f"{self.model.name!r}; allowed: {', '.join(self.model.parameters)}"
                )
        if len(set(names)) != len(names):
            raise ValueError(f"design variable names must be unique; got {names}")
        n, nu = self.model.n, self.model.nu
        if nu:
            lower, upper = (
                _pair("force_bounds", self.force_bounds, "(lower, upper)")
                if self.force_bounds is not None
                else (-np.inf, np.inf)
            )
            self.force_bounds = check_bounds("force_bounds", lower, upper, (nu,))
            start = np.zeros(nu) if self.force_start is None else self.force_start
            self.force_start = np.clip(check_array("force_start", start, (nu,)), *self.force_bounds)
        elif self.force_bounds is not None:
            raise ValueError(f"force_bounds given, but model {self.model.name!r} has no forces")
        nx = self.model.nx
        if nx:
            lower, upper = (
                _pair("state_bounds", self.state_bounds, "(lower, upper)")
                if self.state_bounds is not None
                else (-np.inf, np.inf)
            )
            self.state_bounds = check_bounds("state_bounds", lower, upper, (nx,))
        elif self.state_bounds is not None:
            raise ValueError(f"state_bounds given, but model {self.model.name!r} has no first-order states")
        bcs = []
        if self.initial_state is not None:
            q0, v0, x0 = _state_entries(self.model, "initial_state", self.initial_state, ("q0", "qd0", "x0"))
            if nx and x0 is None:
                raise ValueError(
                    f"initial_state: model {self.model.name!r} has first-order states "
                    f"({', '.join(self.model.state_names)}); give their initial values as the third entry, "
                    f"initial_state=(q0, qd0, x0)"
                )
            q0 = np.zeros(0) if n == 0 and q0 is None else check_array("initial_state q0", q0, (n,))
            v0 = np.zeros(0) if n == 0 and v0 is None else check_array("initial_state qd0", v0, (n,))
            self.initial_state = (q0, v0, x0) if nx else (q0, v0)
            parts = [("q", q0), ("qd", v0)] + ([("x", x0)] if nx else [])
            bcs.append(_fix_parts("initial_state", parts, final=False))
        if self.final_state is not None:
            qT, vT, xT = _state_entries(self.model, "final_state", self.final_state, ("qT", "qdT", "xT"))
            parts = []
            if qT is not None:
                parts.append(("q", check_array("final_state qT", qT, (n,))))
            if vT is not None:
                parts.append(("qd", check_array("final_state qdT", vT, (n,))))
            if xT is not None:
                parts.append(("x", xT))
            bcs.append(_fix_parts("final_state", parts, final=True))
        bcs.extend(self.boundary_conditions)
        self._bcs = bcs
        seen = set()
        for group in [*bcs, *self.design_constraints, *self.path_constraints]:
            if group.name in seen:
                raise ValueError(f"constraint group names must be unique; {group.name!r} repeats")
            seen.add(group.name)
            size = group.size
            if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
                raise TypeError(
                    f"constraint {group.name}: size must be an integer >= 1 (rows per time point "
                    f"or per condition); got {type(size).__name__} {size!r}"
                )
            if size < 1:
                raise ValueError(
                    f"constraint {group.name}: size must be an integer >= 1 (rows per time point "
                    f"or per condition); got {size}"
                )
            group.size = int(size)
            if not callable(group.fn):
                raise TypeError(f"constraint {group.name}: fn must be callable; got {type(group.fn).__name__}")
            check_bounds(f"constraint {group.name}", group.lower, group.upper, (group.size,))
        if self.cost is not None and not isinstance(self.cost, Cost):
            raise TypeError(f"cost must be a dynopt_lite Cost or None; got {type(self.cost).__name__}")
        self._check_output_sizes()

    def _check_output_sizes(self) -> None:
        """Evaluate the user functions once, numerically, at three times of a zero trajectory and check
        that each returns as many rows as its ``size`` says (a mismatch would otherwise surface as a
        dimension error deep inside the NLP assembly). A function that cannot be evaluated there is
        left to the solve to report."""
        n, K = self.model.n, 3
        times = np.linspace(0.0, self.horizon, K)
        zeros = np.zeros((n, K))
        u = np.repeat(self.force_start[:, None], K, axis=1) if self.model.nu else None
        p = self.parameters(self.design_start())
        x = np.zeros((self.model.nx, K)) if self.model.nx else None
        response = Response(times, zeros, zeros.copy(), zeros.copy(), u, p, x)

        def rows_of(fn, *args):
            try:
                with np.errstate(all="ignore"):
                    return np.shape(np.asarray(fn(*args), dtype=complex))
            except Exception:  # noqa: BLE001 - not evaluable at a zero trajectory: the solve will tell
                return None

        def expect(kind, name, shape, wanted, what):
            if shape is not None and shape != wanted:
                raise ValueError(f"{kind} {name!r} returns shape {shape}, but {what}")

        for pc in self.path_constraints:
            shape = rows_of(pc.fn, response)
            shape = (1, *shape) if shape is not None and len(shape) == 1 else shape
            expect(
                "path constraint",
                pc.name,
                shape,
                (pc.size, K),
                f"its size is {pc.size}: fn must return a block ({pc.size}, K) for K time points"
                + (" (or a row (K,))" if pc.size == 1 else ""),
            )
        for dc in self.design_constraints:
            shape = rows_of(dc.fn, p)
            shape = (int(np.prod(shape)),) if shape is not None else None
            expect(
                "design constraint",
                dc.name,
                shape,
                (dc.size,),
                f"its size is {dc.size}: fn must return {dc.size} value(s)",
            )
        for bc in self._bcs:
            ends = (zeros[:, 0], zeros[:, 0], np.zeros(self.model.nx))
            shape = rows_of(bc.evaluate, ends, ends, p)
            shape = (int(np.prod(shape)),) if shape is not None else None
            expect(
                "boundary condition",
                bc.name,
                shape,
                (bc.size,),
                f"its size is {bc.size}: fn must return {bc.size} value(s)",
            )
        if self.cost is not None:
            for term in ("peak", "integral"):
                fn = getattr(self.cost, term)
                if fn is not None:
                    shape = rows_of(fn, response)
                    shape = (1, *shape) if shape is not None and len(shape) == 1 else shape
                    expect("cost term", term, shape, (1, K), "it must return a row (K,) for K time points")

    # -- conveniences used by formulations and solvers ------------------------------------
    @property
    def all_boundary_conditions(self) -> list[BoundaryCondition]:
        """Boundary conditions including those from initial_state/final_state."""
        return list(self._bcs)

    @property
    def design_names(self) -> list[str]:
        return [d.name for d in self.design]

    @property
    def initial_states(self) -> np.ndarray | None:
        """x0, the initial values of the first-order states (None when not fixed or none exist)."""
        if self.initial_state is None or len(self.initial_state) < 3:
            return None
        return self.initial_state[2]

    def design_start(self) -> np.ndarray:
        return np.array([d.start for d in self.design], dtype=float)

    def design_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.array([d.lower for d in self.design], dtype=float),
            np.array([d.upper for d in self.design], dtype=float),
        )

    def parameters(self, design_values) -> dict:
        """The model's parameter mapping with the design variables set to ``design_values``, and the
        entry ``"horizon"``, T (s; unless the model has a parameter of that name): user functions read
        the final time there (a symbol while a formulation with a free horizon traces them)."""
        values = dict(self.model.parameters)
        values.setdefault("horizon", self.horizon)
        for i, d in enumerate(self.design):
            value = design_values[i]
            values[d.name] = float(value) if isinstance(value, (np.floating, np.integer)) else value
        return values

    def with_design(self, design_values, **changes) -> Problem:
        """The same problem with the starting design replaced (bounds kept)."""
        new_design = [DesignVariable(d.name, d.lower, d.upper, v) for d, v in zip(self.design, design_values)]
        return self.replace(design=new_design, **changes)

    def replace(self, **changes) -> Problem:
        """A copy with some fields replaced (re-validated)."""
        fields = {
            k: getattr(self, k)
            for k in (
                "model",
                "horizon",
                "design",
                "force_bounds",
                "initial_state",
                "final_state",
                "boundary_conditions",
                "design_constraints",
                "path_constraints",
                "cost",
                "name",
                "force_start",
                "state_bounds",
            )
        }
        if self.free_horizon is not None:
            fields["horizon"] = self.free_horizon
        fields.update(changes)
        return Problem(**fields)

    def at_horizon(self, horizon: float) -> Problem:
        """The same problem with the fixed horizon ``horizon`` (s): a free-horizon problem at its
        optimal T poses the same discrete problem with T held."""
        return self.replace(horizon=float(horizon))


def _free_horizon(horizon) -> FreeHorizon | None:
    """The FreeHorizon of a ``horizon`` given as one, or as (lower, start, upper); None for a number."""
    if isinstance(horizon, FreeHorizon):
        return FreeHorizon(horizon.lower, horizon.upper, horizon.start)
    if isinstance(horizon, (tuple, list)):
        if len(horizon) != 3:
            raise TypeError(
                f"horizon must be a number T > 0 (s), a FreeHorizon(lower, upper, start) or a triple "
                f"(lower, start, upper); got {horizon!r}"
            )
        lower, start, upper = horizon
        return FreeHorizon(lower, upper, start)
    return None


#: CasADi operations of a table look-up (comparisons and branches): a residual that uses them in t
#: is tabulated in time
_TABLE_OPERATIONS = ("OP_LT", "OP_LE", "OP_EQ", "OP_NE", "OP_NOT", "OP_IF_ELSE_ZERO", "OP_FLOOR", "OP_CEIL")


def _check_symbolic_time(model) -> None:
    """A free horizon makes t = T s a symbol: refuse a model whose residual needs numeric times or
    looks its forces or excitations up in a table of times (comparisons or branches in t: the NLP
    would not be smooth in T, and the table's time axis is fixed in seconds while T moves)."""
    import casadi as ca

    K = 2
    horizon = ca.SX.sym("T")
    t = horizon * ca.DM([[0.25, 0.75]])
    q, qd, qdd = (ca.SX.sym(name, model.n, K) for name in ("q", "qd", "qdd"))
    u = ca.SX.sym("u", model.nu, K) if model.nu else None
    x = ca.SX.sym("x", model.nx, K) if model.nx else None
    others = ca.vertcat(*[ca.vec(v) for v in (q, qd, qdd, u, x) if v is not None])
    allowed = (
        "a fixed horizon (a number, s), or time-dependent terms that are smooth functions of t "
        "written with dynopt_lite.xp"
    )
    try:
        with np.errstate(all="ignore"):
            residual = ca.vec(ca.SX(model.equations(t, q, qd, qdd, u, dict(model.parameters), x)))
        in_time = ca.Function(
            "residual_in_time", [horizon], [ca.substitute(residual, others, ca.DM.zeros(others.shape))]
        )
    except Exception as err:  # noqa: BLE001 - any failure on a symbolic time is the same refusal
        raise ValueError(
            f"horizon: a free horizon needs a model whose residual accepts a symbolic time t = T s; "
            f"model {model.name!r} does not ({type(err).__name__}: {err}). Allowed: {allowed}"
        ) from None
    table = {getattr(ca, name) for name in _TABLE_OPERATIONS if hasattr(ca, name)}
    if any(in_time.instruction_id(k) in table for k in range(in_time.n_instructions())):
        raise ValueError(
            f"horizon: a free horizon on model {model.name!r}, whose forces or excitations are tabulated "
            f"in time (its residual compares or branches on t); allowed: {allowed}"
        )


def _sequence_of(field_name: str, value, kind) -> list:
    """``value`` as a list whose entries are all ``kind`` (a TypeError naming the field otherwise)."""
    if isinstance(value, kind) or isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise TypeError(f"{field_name} must be a sequence of {kind.__name__}; got {type(value).__name__}")
    value = list(value)
    for entry in value:
        if not isinstance(entry, kind):
            raise TypeError(f"{field_name} entries must be {kind.__name__}; got {type(entry).__name__} {entry!r}")
    return value


def _pair(field_name: str, value, what: str) -> tuple:
    """``value`` as a 2-tuple (a TypeError naming the field and the expected form otherwise)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise TypeError(f"{field_name} must be a pair {what}; got {value!r}")
    return tuple(value)


def _state_entries(model, field_name: str, value, names) -> tuple:
    """(q, qd, x) of an ``initial_state`` or ``final_state`` pair or triple; x as an array (nx,) (from
    an array or a mapping state name -> value), or None when not given."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) not in (2, 3):
        raise TypeError(
            f"{field_name} must be a pair ({names[0]}, {names[1]}) or a triple ({', '.join(names)}); got {value!r}"
        )
    q, qd, x = (*value, None) if len(value) == 2 else tuple(value)
    if x is None:
        return q, qd, None
    if not model.nx:
        raise ValueError(f"{field_name}: {names[2]} given, but model {model.name!r} has no first-order states")
    if isinstance(value[2], Mapping):
        unknown = [key for key in x if key not in model.state_names]
        if unknown:
            raise ValueError(
                f"{field_name} {names[2]}: unknown first-order state {unknown[0]!r}; "
                f"allowed: {', '.join(model.state_names)}"
            )
        missing = [name for name in model.state_names if name not in x]
        if missing:
            raise ValueError(
                f"{field_name} {names[2]}: no value for the first-order state {missing[0]!r} of model "
                f"{model.name!r} (a mapping needs every one of {', '.join(model.state_names)})"
            )
        x = [x[name] for name in model.state_names]
    return q, qd, check_array(f"{field_name} {names[2]}", x, (model.nx,))


def _fix_parts(name: str, parts, final: bool) -> BoundaryCondition:
    """The boundary condition ``name`` fixing the parts ("q", "qd" or "x", target) of the initial or
    final state."""
    states = any(kind == "x" for kind, _ in parts)

    def fn(q_start, v_start, q_end, v_end, p, x_start=None, x_end=None):
        from . import xp

        chosen = dict(zip(("q", "qd", "x"), (q_end, v_end, x_end) if final else (q_start, v_start, x_start)))
        values = [chosen[kind] - xp.vector(target, like=chosen[kind]) for kind, target in parts]
        return xp.concat(values)

    return BoundaryCondition(name, fn, sum(np.size(target) for _, target in parts), states=states)
