"""A cart-pole swing-up, written as a user would write a new problem: a model residual, a Problem and
an initial guess (OptimTraj's cart-pole: cart 2.0 kg, pole 0.5 kg at the tip of a 0.5 m pole).

The cart (mass mc, position x) carries a pole of length l with a point mass mp at its tip (angle
theta from hanging down); a horizontal force F on the cart swings the pole up:

    (mc + mp) xdd + mp l cos(theta) thetadd - mp l sin(theta) thetad^2 = F
    mp l cos(theta) xdd + mp l^2 thetadd + mp g l sin(theta) = 0

    minimize integral_0^T F^2 dt  from rest hanging at x = 0 to rest upright at x = d,
    |F| <= 20 N, |x(t_j)| <= 2 m.

The upright pole is open-loop unstable (growth rate sqrt(g (mc + mp) / (l mc)) = 5.0 1/s with the
force held fixed), so :meth:`dynopt_lite.Solution.verify` re-simulates it in windows. The module is not
in the registry of worked examples: ``tests/examples/test_registry.py`` registers it to show how a new example
joins the command line.
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..models import Model
from ..problem import Cost, PathConstraint, Problem

#: Cart travel limit |x| <= CART_LIMIT, m.
CART_LIMIT = 2.0
#: Force limit |F| <= FORCE_LIMIT, N.
FORCE_LIMIT = 20.0


class CartPole(Model):
    """Cart with a pendulum (point mass at the tip); q = (x m, theta rad), one force F (N) on the cart."""

    name = "cartpole"
    coordinate_names = ("x", "theta")
    coordinate_units = ("m", "rad")
    force_names = ("F",)
    parameter_units = {"mc": "kg", "mp": "kg", "l": "m", "g": "m/s^2"}

    def __init__(self, cart_mass: float = 2.0, pole_mass: float = 0.5, pole_length: float = 0.5, gravity: float = 9.81):
        self.parameters = {"mc": cart_mass, "mp": pole_mass, "l": pole_length, "g": gravity}
        self.validate()

    def residual(self, t, q, qd, qdd, u, p):
        sin, cos = xp.sin(q[1, :]), xp.cos(q[1, :])
        moment = p["mp"] * p["l"]
        cart = (p["mc"] + p["mp"]) * qdd[0, :] + moment * cos * qdd[1, :] - moment * sin * qd[1, :] ** 2 - u[0, :]
        pole = moment * cos * qdd[0, :] + moment * p["l"] * qdd[1, :] + moment * p["g"] * sin
        return xp.stack([cart, pole], like=q)


def swing_up_problem(pole_length: float = 0.5, horizon: float = 2.0, distance: float = 1.0) -> Problem:
    """Rest hanging at x = 0 to rest upright at x = distance (m) in ``horizon`` s, least integral of F^2
    (N^2 s)."""
    return Problem(
        CartPole(pole_length=pole_length),
        horizon,
        force_bounds=([-FORCE_LIMIT], [FORCE_LIMIT]),
        initial_state=([0.0, 0.0], [0.0, 0.0]),
        final_state=([distance, np.pi], [0.0, 0.0]),
        path_constraints=[PathConstraint("cart_position", lambda r: r.q[0, :], -CART_LIMIT, CART_LIMIT)],
        cost=Cost(integral=lambda r: r.u[0, :] ** 2),
        name="cartpole_swing_up",
    )


def swing_up_guess(problem: Problem):
    """Straight line in (x, theta) from the start to the end state, no force: a callable
    t -> (q, qd, qdd, u) for :func:`dynopt_lite.solve`'s ``initial_guess``."""
    end, horizon = np.asarray(problem.final_state[0], dtype=float), problem.horizon

    def at(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = end[:, None] * (t / horizon)[None, :]
        qd = np.repeat(end[:, None] / horizon, t.size, axis=1)
        return q, qd, np.zeros_like(q), np.zeros((1, t.size))

    return at


__all__ = ["CART_LIMIT", "FORCE_LIMIT", "CartPole", "swing_up_problem", "swing_up_guess"]
