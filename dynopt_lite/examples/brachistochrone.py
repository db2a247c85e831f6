"""The brachistochrone: a bead slides without friction down a wire from (0, 0) to an end point below it,
in least time. A minimum-time problem with a free final time and first-order states.

The wire's direction is the control. With s the arc length along the wire (m, the coordinate), theta
the angle of the wire's tangent from the downward vertical (rad, the force of the model) and the
bead's position x, y (m, y up; first-order states):

    s'' = g cos theta,      x' = s' sin theta,      y' = -s' cos theta,

    minimize T   from s = s' = 0, (x, y) = (0, 0) at t = 0 to (x, y) = end at t = T,
    0 <= theta <= pi,  T free in [0.1, 3] s.

The optimum is Bernoulli's cycloid through the origin and the end point (the lessons and the tests
compute its time independently; none is computed here). Written as a user writes a model with
first-order states; lesson 15 and ``tests/formulations/test_free_time.py`` solve it. Not in the
registry of worked examples (like :mod:`dynopt_lite.examples.cartpole`).
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..models.base import Model
from ..problem import Cost, FreeHorizon, Problem
from ..validation import check_finite_scalar

#: Gravitational acceleration of the bead, m/s^2.
GRAVITY = 9.81
#: The end point of the benchmark (x, y), m: the issue's acceptance problem.
END = (1.0, -0.65)


class Bead(Model):
    """A bead on a frictionless wire in a vertical plane, the wire's direction the control.

    Coordinate s (m, arc length); force theta (rad, the tangent's angle from the downward vertical);
    first-order states x, y (m, the bead's position, y up); parameter g (m/s^2).
    """

    name = "bead"
    coordinate_names = ("s",)
    coordinate_units = ("m",)
    force_names = ("theta",)
    state_names = ("x", "y")
    parameter_units = {"g": "m/s^2"}

    def __init__(self, gravity: float = GRAVITY):
        self.parameters = {"g": check_finite_scalar("gravity (m/s^2)", gravity, positive=True)}
        self.validate()

    def residual(self, t, q, qd, qdd, u, p, x=None):
        """s'' - g cos theta (m/s^2)."""
        return xp.stack([qdd[0, :] - p["g"] * xp.cos(u[0, :])], like=q)

    def state_derivative(self, t, q, qd, x, u, p):
        """(x', y') = s' (sin theta, -cos theta) (m/s)."""
        return xp.stack([qd[0, :] * xp.sin(u[0, :]), -qd[0, :] * xp.cos(u[0, :])], like=q)


def brachistochrone_problem(end=END, gravity: float = GRAVITY, horizon=(0.1, 3.0, 0.6)) -> Problem:
    """Least time from (0, 0) to ``end`` = (x, y) m (x > 0, y < 0) under ``gravity`` (m/s^2).

    ``horizon`` is (lower, upper, start) of the free final time, s.
    """
    end = np.asarray(end, dtype=float)
    if end.shape != (2,) or not np.all(np.isfinite(end)) or end[0] <= 0 or end[1] >= 0:
        raise ValueError(f"end must be a point (x, y) in m with x > 0 and y < 0 (below the start); got {end!r}")
    return Problem(
        Bead(gravity),
        FreeHorizon(*horizon),
        force_bounds=([0.0], [np.pi]),
        initial_state=([0.0], [0.0], [0.0, 0.0]),
        final_state=(None, None, [float(end[0]), float(end[1])]),
        cost=Cost(time=1.0),
        name="brachistochrone",
    )


def straight_line_guess(problem: Problem, horizon: float | None = None):
    """The straight wire to the end point, travelled at its constant acceleration: a callable
    t -> (q, qd, qdd, u) for :func:`dynopt_lite.solve`'s ``initial_guess`` (T at ``horizon``, s; default
    the free horizon's start)."""
    end = np.asarray(problem.final_state[2], dtype=float)
    horizon = problem.free_horizon.start if horizon is None else float(horizon)
    length, angle = float(np.hypot(*end)), float(np.arctan2(end[0], -end[1]))

    def at(t):
        s = (np.atleast_1d(np.asarray(t, dtype=float)) / horizon)[None, :]
        return length * s**2, 2 * length * s / horizon, 2 * length / horizon**2 + 0 * s, np.full((1, s.size), angle)

    return at
