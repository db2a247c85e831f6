"""Reference simulation: the model's forward dynamics integrated with a tight-tolerance integrator.

This is the a-posteriori check of every optimum (re-simulate the optimal design and forces) and the
default source of initial guesses (simulate the starting design). It uses only NumPy/SciPy and the
model residual, through :meth:`Model.forward_dynamics`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp


class Trajectory:
    """A simulated trajectory: callable t -> (q, qd, qdd, u) blocks, plus the raw ODE solution."""

    def __init__(self, problem, params, force, ode_solution):
        self.problem, self.params, self.force, self.ode = problem, params, force, ode_solution
        self.t_end = ode_solution.t[-1]

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = self.ode.sol(np.clip(t, 0.0, self.t_end))
        n = self.problem.model.n
        q, qd = x[:n], x[n:]
        u = self.force(t) if self.force is not None else None
        qdd = self.problem.model.forward_dynamics(t, q, qd, u, self.params)
        return q, qd, qdd, u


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
) -> Trajectory:
    """Integrate the equations of motion of ``problem.model`` over [0, T].

    Parameters
    ----------
    problem : Problem
    design : array, optional
        Design variable values (default: the problem's starting design).
    force : callable t -> (nu, K), optional
        Force history (default: the problem's constant starting forces).
    initial_state : (q0, qd0), optional
        Default: the problem's ``initial_state``.
    rtol, atol : float
        Tolerances of the DOP853 integrator.
    max_step : float, optional
        Largest step in s (default T / 200, so that short input features such as a road bump are
        not stepped over; accuracy itself is left to the error control).
    """
    model = problem.model
    design = problem.design_start() if design is None else np.asarray(design, dtype=float)
    params = problem.parameters(design)
    if force is None and model.nu:
        force = constant_force(problem.force_start)
    state = initial_state if initial_state is not None else problem.initial_state
    if state is None:
        raise ValueError(f"simulate: problem {problem.name!r} has no initial_state; pass initial_state=(q0, qd0)")
    x0 = np.concatenate([np.ravel(state[0]), np.ravel(state[1])]).astype(float)
    n = model.n
    T = problem.horizon if t_end is None else t_end

    accelerations = _compiled_accelerations(model, params, T)

    def rhs(t, x):
        tt = np.array([t])
        u = force(tt) if force is not None else None
        qdd = accelerations(tt, x[:n, None], x[n:, None], u)
        return np.concatenate([x[n:], np.ravel(qdd)])

    ode = solve_ivp(
        rhs,
        (0.0, T),
        x0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
        max_step=max_step if max_step is not None else T / 200,
    )
    if not ode.success:
        raise RuntimeError(f"simulate: the integrator failed: {ode.message}")
    return Trajectory(problem, params, force, ode)


def _compiled_accelerations(model, params, horizon):
    """Forward dynamics for one time point, fast: M and R(qdd = 0) from the model residual compiled
    once into a CasADi Function, then a NumPy solve. Falls back to the model's NumPy
    ``forward_dynamics`` when the residual cannot take a symbolic time (e.g. tabulated inputs) or
    the compiled version disagrees with it at a test point."""
    n, nu = model.n, model.nu
    numeric = lambda t, q, qd, u: model.forward_dynamics(t, q, qd, u, params)  # noqa: E731
    try:
        t, q, qd, qdd = ca.SX.sym("t"), ca.SX.sym("q", n, 1), ca.SX.sym("qd", n, 1), ca.SX.sym("qdd", n, 1)
        u = ca.SX.sym("u", nu, 1) if nu else None
        r = model.residual(t, q, qd, qdd, u, params)
        M = ca.jacobian(r, qdd)
        r0 = ca.substitute(r, qdd, ca.DM.zeros(n, 1))
        inputs = [t, q, qd] + ([u] if nu else [])
        fn = ca.Function("mass_and_bias", inputs, [M, r0])
    except Exception:  # the residual needs numeric time: keep the NumPy path
        return numeric

    def compiled(t, q, qd, u):
        args = [float(t[0]), q, qd] + ([u] if nu else [])
        M_value, r0_value = fn(*args)
        return np.linalg.solve(M_value.full(), -r0_value.full())

    rng = np.random.default_rng(1)
    t_test = np.array([0.37 * horizon])
    q_test, qd_test = 0.1 * rng.standard_normal((n, 1)), 0.1 * rng.standard_normal((n, 1))
    u_test = rng.standard_normal((nu, 1)) if nu else None
    expected = np.asarray(numeric(t_test, q_test, qd_test, u_test), dtype=float)
    try:
        got = compiled(t_test, q_test, qd_test, u_test)
    except Exception:
        return numeric
    if not np.allclose(got, expected, rtol=1e-9, atol=1e-9 * max(1.0, np.max(np.abs(expected)))):
        return numeric
    return compiled
