"""Reference simulation: the model's forward dynamics integrated with a tight-tolerance integrator.

This is the a-posteriori check of every optimum (re-simulate the optimal design and forces) and the
default source of initial guesses (simulate the starting design). It uses only NumPy/SciPy and the
model residual, through :meth:`Model.forward_dynamics`. A model's first-order states x are integrated
with the coordinates: the ODE state is (q, qd, x), with x' = g(t, q, qd, x, u) from
:meth:`Model.state_derivative`.

An open-loop unstable motion (a pole balanced upright, an arm whose forearm rotation diverges with
the torques held fixed) amplifies every error of a replay over [0, T], the integrator's included, like
exp(lambda t), lambda the largest real part of the eigenvalues of the linearized dynamics

    d(delta x)/dt = A delta x,   A = [[0, I], [d qdd / d q, d qdd / d qd]],   x = (q, qd),

with d qdd / d(q, qd) = -M^-1 dR/d(q, qd) from the residual R = M qdd + ... (:func:`growth_rates`).
Such a motion is re-simulated in windows (:func:`window_starts`, :func:`simulate_windows`): each
window starts from the solution's own grid state and lasts about :data:`WINDOW_GROWTH` / lambda, so
the re-simulation measures the transcription's defects, amplified by at most about
exp(:data:`WINDOW_GROWTH`), and not the instability of the replay.

Every integration here has a budget of :data:`REPLAY_BUDGET` right-hand-side evaluations
(:func:`dop853`). A replay that runs away (velocities growing without bound, or a motion so stiff
that the explicit integrator crawls) would otherwise take hours at these tolerances; past the budget
it raises :class:`ReplayDiverged`, which says where it stopped.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

#: Exponent of the error amplification allowed in one re-simulation window: a window lasts
#: WINDOW_GROWTH / lambda s for the largest growth rate lambda (1/s) along the motion (e^2 = 7.4).
WINDOW_GROWTH = 2.0

#: Right-hand-side evaluations one integration may use before it is abandoned (:func:`dop853`): about
#: four times the largest replay of the examples (the arm's open-loop replay over [0, T] at rtol
#: 1e-10; benchmarks/README.md, "Re-simulation budget", measures them), so more is a runaway.
REPLAY_BUDGET = 200_000


class ReplayDiverged(RuntimeError):
    """A re-simulation exceeded its budget of right-hand-side evaluations (:data:`REPLAY_BUDGET`):
    the replayed motion runs away or is too stiff for the explicit integrator. ``t`` is the time
    (s) it had reached, ``span`` the interval it was asked for, ``budget`` the evaluations it spent."""

    def __init__(self, message, t, span, budget):
        super().__init__(message)
        self.t, self.span, self.budget = t, span, budget


class _BudgetSpent(Exception):
    """Raised inside the right-hand side when the budget is spent (caught by :func:`dop853`)."""


def dop853(rhs, span, y0, rtol, atol, budget: int | None = None, **options):
    """``scipy.integrate.solve_ivp(rhs, span, y0, method="DOP853", ...)`` with at most ``budget``
    evaluations of ``rhs`` (default :data:`REPLAY_BUDGET`).

    Raises
    ------
    ReplayDiverged
        When the budget is spent, naming the time reached.
    RuntimeError
        When the integrator itself fails (its message).
    """
    spent, budget = 0, REPLAY_BUDGET if budget is None else budget

    def counted(t, y):
        nonlocal spent
        spent += 1
        if spent > budget:
            raise _BudgetSpent(t)
        return rhs(t, y)

    try:
        ode = solve_ivp(counted, span, y0, method="DOP853", rtol=rtol, atol=atol, **options)
    except _BudgetSpent as stop:
        t = float(stop.args[0])
        raise ReplayDiverged(
            f"the re-simulation gave up at t = {t:.6g} s of [{span[0]:.6g}, {span[1]:.6g}] s after {budget} "
            "right-hand-side evaluations: the replayed motion runs away (or is too stiff for DOP853), so "
            "re-simulation cannot confirm this solution",
            t,
            span,
            budget,
        ) from None
    if not ode.success:
        raise RuntimeError(f"the integrator failed: {ode.message}")
    return ode


class Trajectory:
    """A simulated trajectory: callable t -> (q, qd, qdd, u) blocks, plus the raw ODE solution;
    ``states(t)`` gives the first-order states x (nx, K) (empty rows for a model without them).

    ``windows`` holds the start times (s) of its re-simulation windows: ``[0.0]`` for one replay;
    ``evaluations`` the right-hand-side evaluations the integration used (against
    :data:`REPLAY_BUDGET`)."""

    def __init__(self, problem, params, force, ode_solution):
        self.problem, self.params, self.force, self.ode = problem, params, force, ode_solution
        self.t_start, self.t_end = ode_solution.t[0], ode_solution.t[-1]
        self.windows = np.array([self.t_start])
        self.evaluations = int(ode_solution.nfev)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = self.ode.sol(np.clip(t, self.t_start, self.t_end))
        model = self.problem.model
        n = model.n
        q, qd, x = y[:n], y[n : 2 * n], y[2 * n :]
        u = self.force(t) if self.force is not None else None
        qdd = model.solve_accelerations(t, q, qd, u, self.params, x)
        return q, qd, qdd, u

    def states(self, t) -> np.ndarray:
        """The first-order states x at the times ``t``, (nx, K)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self.ode.sol(np.clip(t, self.t_start, self.t_end))[2 * self.problem.model.n :]


def constant_force(values):
    """Force interpolant that is constant in time (values: length nu)."""
    values = np.asarray(values, dtype=float)
    return lambda t: np.repeat(values[:, None], np.size(t), axis=1)


def simulate(
    problem,
    design=None,
    force=None,
    initial_state=None,
    t_end=None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float | None = None,
    t_start: float = 0.0,
) -> Trajectory:
    """Integrate the equations of motion of ``problem.model`` over [t_start, T] (default [0, T]).

    Parameters
    ----------
    problem : Problem
    design : array, optional
        Design variable values (default: the problem's starting design).
    force : callable t -> (nu, K), optional
        Force history (default: the problem's constant starting forces).
    initial_state : (q0, qd0) or (q0, qd0, x0), optional
        The state at ``t_start`` (x0 for a model with first-order states). Default: the problem's
        ``initial_state``.
    t_end : float, optional
        End time, s (default the horizon T).
    rtol, atol : float
        Tolerances of the DOP853 integrator.
    max_step : float, optional
        Largest step in s (default T / 200, so that short input features such as a road bump are
        not stepped over; accuracy itself is left to the error control).
    t_start : float
        Start time, s (a window of :func:`simulate_windows`).
    """
    model = problem.model
    design = problem.design_start() if design is None else np.asarray(design, dtype=float)
    params = problem.parameters(design)
    if force is None and model.nu:
        force = constant_force(problem.force_start)
    state = initial_state if initial_state is not None else problem.initial_state
    if state is None:
        raise ValueError(f"simulate: problem {problem.name!r} has no initial_state; pass initial_state=(q0, qd0)")
    T = problem.horizon if t_end is None else t_end
    accelerations = _compiled_accelerations(model, params, T)
    return _integrate(problem, params, force, state, (float(t_start), T), accelerations, rtol, atol, max_step)


def _integrate(problem, params, force, state, span, accelerations, rtol, atol, max_step) -> Trajectory:
    """DOP853 from ``state`` over ``span`` with the forward dynamics ``accelerations``."""
    model = problem.model
    n, nx = model.n, model.nx
    if nx and (len(state) < 3 or state[2] is None):
        raise ValueError(
            f"simulate: model {model.name!r} has first-order states ({', '.join(model.state_names)}); "
            "the initial state must be (q0, qd0, x0)"
        )
    parts = [state[0], state[1]] + ([state[2]] if nx else [])
    y0 = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in parts])

    def rhs(t, y):
        tt = np.array([t])
        u = force(tt) if force is not None else None
        q, qd, x = y[:n, None], y[n : 2 * n, None], y[2 * n :, None]
        qdd = accelerations(tt, q, qd, u, x)
        rates = [np.ravel(np.real(model.state_derivative(tt, q, qd, x, u, params)))] if nx else []
        return np.concatenate([y[n : 2 * n], np.ravel(qdd), *rates])

    step = max_step if max_step is not None else problem.horizon / 200
    ode = dop853(rhs, span, y0, rtol, atol, dense_output=True, max_step=step)
    return Trajectory(problem, params, force, ode)


class WindowedTrajectory:
    """Re-simulation windows joined into one trajectory: callable t -> (q, qd, qdd, u) blocks, each
    time taken from the window that contains it (window k covers [t_k, t_k+1), the last one [t_k, T]).

    Attributes: ``segments`` (one :class:`Trajectory` per window), ``windows`` (their start times, s),
    ``t_end`` (T, s), ``evaluations`` (the most right-hand-side evaluations one window used)."""

    def __init__(self, segments):
        self.segments = list(segments)
        self.windows = np.array([segment.t_start for segment in self.segments])
        self.t_end = self.segments[-1].t_end
        first = self.segments[0]
        self.problem, self.params, self.force = first.problem, first.params, first.force
        self.evaluations = max(segment.evaluations for segment in self.segments)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        owner = np.clip(np.searchsorted(self.windows, t, side="right") - 1, 0, len(self.segments) - 1)
        blocks = None
        for k in np.unique(owner):
            at = owner == k
            values = self.segments[k](t[at])
            if blocks is None:
                blocks = [None if v is None else np.zeros((v.shape[0], t.size)) for v in values]
            for block, value in zip(blocks, values):
                if block is not None:
                    block[:, at] = value
        return tuple(blocks)

    def states(self, t) -> np.ndarray:
        """The first-order states x at the times ``t``, (nx, K), each from the window that contains it."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        owner = np.clip(np.searchsorted(self.windows, t, side="right") - 1, 0, len(self.segments) - 1)
        block = np.zeros((self.problem.model.nx, t.size))
        for k in np.unique(owner):
            block[:, owner == k] = self.segments[k].states(t[owner == k])
        return block


def window_starts(grid_times, window: float) -> np.ndarray:
    """Indices of the grid points where re-simulation windows start: from point 0, each window runs
    to the farthest grid point at most ``window`` s later (at least one interval). ``window`` >= T
    (or inf) gives the single window [0]."""
    grid_times = np.asarray(grid_times, dtype=float)
    starts, k, last = [0], 0, grid_times.size - 1
    if not window > 0:
        raise ValueError(f"window must be a number of seconds > 0 (inf: one window); got {window!r}")
    while True:
        reach = int(np.searchsorted(grid_times, grid_times[k] + window * (1 + 1e-9), side="right") - 1)
        k = max(reach, k + 1)
        if k >= last:
            return np.array(starts)
        starts.append(k)


def simulate_windows(problem, design, force, grid_times, grid_q, grid_qd, starts, rtol=1e-10, atol=1e-12, grid_x=None):
    """Re-simulate in windows, each started from the grid state at the window's first point.

    ``grid_times`` (K,), ``grid_q``, ``grid_qd`` (n, K), ``grid_x`` (nx, K, for a model with
    first-order states): the solution at its grid points; ``starts``:
    indices of the window starts (:func:`window_starts`), the first 0. The first window starts from
    the problem's initial state when it has one. Returns a :class:`WindowedTrajectory` (or the
    :class:`Trajectory` itself for one window)."""
    ends = list(starts[1:]) + [len(grid_times) - 1]
    params = problem.parameters(np.asarray(design, dtype=float))
    accelerations = _compiled_accelerations(problem.model, params, problem.horizon)
    segments = []
    for first, last in zip(starts, ends):
        state = (grid_q[:, first], grid_qd[:, first]) + ((grid_x[:, first],) if problem.model.nx else ())
        if first == 0 and problem.initial_state is not None:
            state = problem.initial_state
        span = (float(grid_times[first]), float(grid_times[last]))
        segments.append(_integrate(problem, params, force, state, span, accelerations, rtol, atol, None))
    return segments[0] if len(segments) == 1 else WindowedTrajectory(segments)


def growth_rates(problem, design, t, q, qd, u=None, x=None) -> np.ndarray:
    """Largest real part of the eigenvalues of the linearized dynamics (forces held fixed), 1/s, at
    each of the K points ``t`` (K,), ``q``, ``qd`` (n, K), ``u`` (nu, K): see the module docstring;
    NaN at a point whose state or linearization is not finite. For a model with first-order states
    (``x`` (nx, K)) the linearization is that of the whole state (q, qd, x).

    The partial derivatives of the residual come from CasADi (exact); a residual that cannot take
    symbols falls back to central differences of :meth:`Model.forward_dynamics`."""
    model = problem.model
    params = problem.parameters(np.asarray(design, dtype=float))
    if model.nx:
        return _full_state_growth_rates(model, params, t, q, qd, u, x)
    n, nu = model.n, model.nu
    t = np.atleast_1d(np.asarray(t, dtype=float))
    q, qd = np.asarray(q, dtype=float).reshape(n, -1), np.asarray(qd, dtype=float).reshape(n, -1)
    u = np.asarray(u, dtype=float).reshape(nu, -1) if nu else None
    try:
        partials = _residual_partials(model, params)
    except Exception:  # noqa: BLE001 - the residual needs numeric time: differences instead
        partials = None
    rates = np.full(t.size, np.nan)
    for k in range(t.size):
        uk = u[:, k : k + 1] if nu else None
        if not (np.all(np.isfinite(q[:, k])) and np.all(np.isfinite(qd[:, k]))):
            continue
        try:
            if partials is not None:
                args = [float(t[k]), q[:, k], qd[:, k], np.zeros(n)] + ([uk] if nu else [])
                mass, bias = (m.full() for m in partials(*args)[:2])
                qdd = np.linalg.solve(mass, -bias)
                d_q, d_qd = (m.full() for m in partials(*(args[:3] + [qdd] + args[4:]))[2:])
                d_q, d_qd = -np.linalg.solve(mass, d_q), -np.linalg.solve(mass, d_qd)
            else:
                d_q, d_qd = _difference_partials(model, params, t[k : k + 1], q[:, k], qd[:, k], uk)
        except np.linalg.LinAlgError:  # a singular mass matrix: no linearization at this point
            continue
        A = np.block([[np.zeros((n, n)), np.eye(n)], [d_q, d_qd]])
        if np.all(np.isfinite(A)):
            rates[k] = float(np.max(np.linalg.eigvals(A).real))
    return rates


def _full_state_growth_rates(model, params, t, q, qd, u, x) -> np.ndarray:
    """:func:`growth_rates` of a model with first-order states: eigenvalues of d(qd, qdd, g)/d(q, qd, x)
    by CasADi (NaN everywhere when the model cannot take symbols)."""
    n, nu, nx = model.n, model.nu, model.nx
    t = np.atleast_1d(np.asarray(t, dtype=float))
    rates = np.full(t.size, np.nan)
    try:
        tt, qs, qds, xs = ca.SX.sym("t"), ca.SX.sym("q", n, 1), ca.SX.sym("qd", n, 1), ca.SX.sym("x", nx, 1)
        us = ca.SX.sym("u", nu, 1) if nu else None
        y = ca.vertcat(qs, qds, xs)
        qdd = model.solve_accelerations(tt, qs, qds, us, params, xs)
        flow = ca.vertcat(qds, qdd, model.state_derivative(tt, qs, qds, xs, us, params))
        jacobian = ca.Function("flow_jacobian", [tt, y] + ([us] if nu else []), [ca.jacobian(flow, y)])
    except Exception:  # noqa: BLE001 - not traceable: no linearization
        return rates
    states = np.vstack([np.asarray(v, dtype=float).reshape(-1, t.size) for v in (q, qd, x)])
    for k in range(t.size):
        if not np.all(np.isfinite(states[:, k])):
            continue
        args = [float(t[k]), states[:, k]] + ([np.asarray(u, dtype=float).reshape(nu, -1)[:, k]] if nu else [])
        A = jacobian(*args).full()
        if np.all(np.isfinite(A)):
            rates[k] = float(np.max(np.linalg.eigvals(A).real))
    return rates


def _residual_partials(model, params):
    """CasADi Function (t, q, qd, qdd[, u]) -> (dR/dqdd, R(qdd = 0), dR/dq, dR/dqd)."""
    n, nu = model.n, model.nu
    t, q, qd, qdd = ca.SX.sym("t"), ca.SX.sym("q", n, 1), ca.SX.sym("qd", n, 1), ca.SX.sym("qdd", n, 1)
    u = ca.SX.sym("u", nu, 1) if nu else None
    r = model.residual(t, q, qd, qdd, u, params)
    outputs = [ca.jacobian(r, qdd), ca.substitute(r, qdd, ca.DM.zeros(n, 1)), ca.jacobian(r, q), ca.jacobian(r, qd)]
    return ca.Function("residual_partials", [t, q, qd, qdd] + ([u] if nu else []), outputs)


def _difference_partials(model, params, t, q, qd, u):
    """(d qdd / d q, d qdd / d qd) at one point by central differences of the forward dynamics."""
    n = model.n
    x = np.concatenate([q, qd]).astype(float)
    columns = []
    for i in range(2 * n):
        step = 1e-6 * (1.0 + abs(x[i]))
        plus, minus = x.copy(), x.copy()
        plus[i] += step
        minus[i] -= step
        high = model.forward_dynamics(t, plus[:n, None], plus[n:, None], u, params)
        low = model.forward_dynamics(t, minus[:n, None], minus[n:, None], u, params)
        columns.append(np.ravel(np.real(high - low)) / (2 * step))
    jac = np.array(columns).T
    return jac[:, :n], jac[:, n:]


def _compiled_accelerations(model, params, horizon):
    """Forward dynamics for one time point, fast: M and R(qdd = 0) from the model residual compiled
    once into a CasADi Function, then a NumPy solve; a callable (t, q, qd, u, x) -> qdd (x: the
    first-order states, ignored by a model without them). Falls back to the model's NumPy
    ``forward_dynamics`` when the residual cannot take a symbolic time (e.g. tabulated inputs) or
    the compiled version disagrees with it at a test point."""
    n, nu, nx = model.n, model.nu, model.nx
    numeric = lambda t, q, qd, u, x: model.solve_accelerations(t, q, qd, u, params, x)  # noqa: E731
    if n == 0:
        return lambda t, q, qd, u, x: np.zeros((0, 1))
    try:
        t, q, qd, qdd = ca.SX.sym("t"), ca.SX.sym("q", n, 1), ca.SX.sym("qd", n, 1), ca.SX.sym("qdd", n, 1)
        u = ca.SX.sym("u", nu, 1) if nu else None
        x = ca.SX.sym("x", nx, 1) if nx else None
        r = model.equations(t, q, qd, qdd, u, params, x)
        M = ca.jacobian(r, qdd)
        r0 = ca.substitute(r, qdd, ca.DM.zeros(n, 1))
        inputs = [t, q, qd] + ([u] if nu else []) + ([x] if nx else [])
        fn = ca.Function("mass_and_bias", inputs, [M, r0])
    except Exception:  # the residual needs numeric time: keep the NumPy path
        return numeric

    def compiled(t, q, qd, u, x):
        args = [float(t[0]), q, qd] + ([u] if nu else []) + ([x] if nx else [])
        M_value, r0_value = fn(*args)
        return np.linalg.solve(M_value.full(), -r0_value.full())

    rng = np.random.default_rng(1)
    t_test = np.array([0.37 * horizon])
    q_test, qd_test = 0.1 * rng.standard_normal((n, 1)), 0.1 * rng.standard_normal((n, 1))
    u_test = rng.standard_normal((nu, 1)) if nu else None
    x_test = rng.standard_normal((nx, 1)) if nx else None
    expected = np.asarray(numeric(t_test, q_test, qd_test, u_test, x_test), dtype=float)
    try:
        got = compiled(t_test, q_test, qd_test, u_test, x_test)
    except Exception:
        return numeric
    if not np.allclose(got, expected, rtol=1e-9, atol=1e-9 * max(1.0, np.max(np.abs(expected)))):
        return numeric
    return compiled
