"""Starting points of a solve (numerics shared by the session, lessons and panels).

    starting_point()      (trajectory or None, design) that start a formulation, from ``initial_guess``
    trajectory_source()   the trajectory of an initial guess: a Solution, a callable, "simulation"
                          (a simulation of the starting design) or "interpolation" (a straight line)
    time_scaled_guess()   an optimum of one problem stretched to the horizon of another

A related problem of another duration (a faster step, a slower lift) starts best from the same
sequence of postures at the new pace: the velocities and accelerations scale with the pace, the
forces are kept.
"""

from __future__ import annotations

import warnings

import numpy as np

from .callers import outside_stacklevel
from .problem import Problem
from .results import Solution
from .simulation import constant_force, simulate
from .validation import check_choice

__all__ = ["checked_trajectory", "interpolation", "starting_point", "time_scaled_guess", "trajectory_source"]


def time_scaled_guess(solution: Solution, problem: Problem):
    """The trajectory of ``solution`` stretched to the horizon of ``problem``: a starting point.

    With r = T_old / T_new: q(t) = q*(r t), qd(t) = r qd*(r t), qdd(t) = r^2 qdd*(r t), u(t) = u*(r t),
    so the motion is the same sequence of postures, faster or slower.

    Parameters
    ----------
    solution : Solution
        An optimum (any formulation and grid); its interpolant is evaluated.
    problem : Problem
        The problem to start; only its horizon (s) is read.

    Returns
    -------
    callable
        t -> (q, qd, qdd, u) for ``initial_guess=`` of :func:`dynopt_lite.solve`.
    """
    if not isinstance(solution, Solution):
        raise TypeError(f"time_scaled_guess: solution must be a dynopt_lite Solution; got {type(solution).__name__}")
    if not isinstance(problem, Problem):
        raise TypeError(f"time_scaled_guess: problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    old_horizon = solution.problem.horizon
    ratio = old_horizon / problem.horizon

    def at(t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) * ratio, 0.0, old_horizon)
        q, qd, qdd, u = solution.interpolant(t)
        return q, ratio * qd, ratio**2 * qdd, u

    return at


def starting_point(problem: Problem, initial_guess, entry):
    """(trajectory or None, design) that start formulation ``entry``: a trajectory for those that
    represent one (:func:`trajectory_source`), only the design for the others (a Solution's design,
    or the problem's starting design for "simulation")."""
    if entry.takes_trajectory(problem):
        return trajectory_source(problem, initial_guess)
    if isinstance(initial_guess, Solution):
        return None, initial_guess.design_vector
    if isinstance(initial_guess, str) and initial_guess == "simulation":
        return None, problem.design_start()
    raise ValueError(
        f"initial_guess for formulation {entry.name!r} must be 'simulation' (start at the "
        f"problem's starting design) or a Solution (start at its design): the formulation "
        f"simulates every design itself, so a trajectory cannot start it; got {initial_guess!r}"
    )


def trajectory_source(problem: Problem, initial_guess):
    """(callable t -> (q, qd, qdd, u), design) for the requested initial guess: a Solution (its
    interpolant and design), a callable (checked by :func:`checked_trajectory`), "simulation" or
    "interpolation"."""
    if isinstance(initial_guess, Solution):
        return initial_guess.interpolant, initial_guess.design_vector
    if callable(initial_guess):
        return checked_trajectory(problem, initial_guess), problem.design_start()
    check_choice("initial_guess", initial_guess, ("simulation", "interpolation"))
    design = problem.design_start()
    if initial_guess == "simulation":
        if problem.initial_state is not None:
            return simulate(problem, design, rtol=1e-8, atol=1e-10), design
        warnings.warn(
            f"initial_guess='simulation' needs an initial state, which problem {problem.name!r} "
            "does not fix; using 'interpolation' (give a callable t -> (q, qd, qdd, u) for a better "
            "start)",
            stacklevel=outside_stacklevel(),
        )
    return interpolation(problem), design


def checked_trajectory(problem: Problem, trajectory):
    """Wrap a user trajectory t -> (q, qd, qdd, u), checking the shapes it returns."""
    n, nu = problem.model.n, problem.model.nu

    def at(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        values = trajectory(t)
        if not isinstance(values, (tuple, list)) or len(values) != 4:
            raise TypeError("initial_guess callable must return a tuple (q, qd, qdd, u)")
        out = []
        for name, value, rows in zip(("q", "qd", "qdd", "u"), values, (n, n, n, nu)):
            if name == "u" and nu == 0:
                out.append(None)
                continue
            if value is None and name == "u":
                value = np.repeat(problem.force_start[:, None], t.size, axis=1)
            value = np.asarray(value, dtype=float)
            if value.shape != (rows, t.size):
                raise ValueError(
                    f"initial_guess callable: {name} must have shape ({rows}, {t.size}) for "
                    f"{t.size} times; got {value.shape}"
                )
            if not np.all(np.isfinite(value)):
                raise ValueError(f"initial_guess callable: {name} contains NaN or infinite values")
            out.append(value)
        return tuple(out)

    return at


def interpolation(problem: Problem):
    """Straight line between the given initial and final displacements (zeros where not given)."""
    n, T = problem.model.n, problem.horizon
    q0 = problem.initial_state[0] if problem.initial_state is not None else np.zeros(n)
    qT = q0
    if problem.final_state is not None and problem.final_state[0] is not None:
        qT = np.asarray(problem.final_state[0], dtype=float)
    force = constant_force(problem.force_start) if problem.model.nu else None

    def at(t):
        t = np.atleast_1d(t)
        s = t / T
        q = q0[:, None] * (1 - s) + qT[:, None] * s
        qd = np.repeat(((qT - q0) / T)[:, None], t.size, axis=1)
        return q, qd, np.zeros_like(q), (force(t) if force is not None else None)

    return at
