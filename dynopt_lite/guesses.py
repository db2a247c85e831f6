"""Starting trajectories built from an earlier optimum (numerics shared by lessons and panels).

    time_scaled_guess()   an optimum of one problem stretched to the horizon of another

A related problem of another duration (a faster step, a slower lift) starts best from the same
sequence of postures at the new pace: the velocities and accelerations scale with the pace, the
forces are kept.
"""

from __future__ import annotations

import numpy as np

from .problem import Problem
from .results import Solution

__all__ = ["time_scaled_guess"]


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
