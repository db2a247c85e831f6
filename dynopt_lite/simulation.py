"""Reference simulation: the model's forward dynamics integrated with a tight-tolerance integrator.

This is the a-posteriori check of every optimum (re-simulate the optimal design and forces) and the
default source of initial guesses (simulate the starting design). It uses only NumPy/SciPy and the
model residual, through :meth:`Model.forward_dynamics`.
"""
from __future__ import annotations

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


def simulate(problem, design=None, force=None, initial_state=None, t_end=None,
             rtol: float = 1e-10, atol: float = 1e-12, max_step: float | None = None) -> Trajectory:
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
        Largest step in s (default T / 1000, so short input features such as a road bump are seen).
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

    def rhs(t, x):
        tt = np.array([t])
        u = force(tt) if force is not None else None
        qdd = model.forward_dynamics(tt, x[:n, None], x[n:, None], u, params)
        return np.concatenate([x[n:], np.ravel(qdd)])

    ode = solve_ivp(rhs, (0.0, T), x0, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                    max_step=max_step if max_step is not None else T / 1000)
    if not ode.success:
        raise RuntimeError(f"simulate: the integrator failed: {ode.message}")
    return Trajectory(problem, params, force, ode)
