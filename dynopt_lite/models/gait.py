"""Planar five-link walker in single stance, with its heel-strike map (benchmark ``gait_5link``).

Links, in chain order from the ground: stance leg (shank + foot), stance thigh, trunk (HAT), swing
thigh, swing leg. The stance foot is a pin at the origin; x forward, y up, gravity (0, -g).

Coordinates: absolute link angles
---------------------------------
``q = (theta_1, ..., theta_5)`` in rad, all measured the same way: the angle of the link's axis from the
vertical, counter-clockwise (backward) positive, so the angular velocity of link j is exactly
``thetad_j``. Each link's axis is the unit vector ``e(theta) = (-sin theta, cos theta)``, pointing

* for the two legs and two thighs: from the link's lower joint to its upper joint (foot to knee, knee
  to hip), on the stance side and on the swing side alike;
* for the trunk: from the hip upward.

All links upright is ``q = 0``; a stance leg leaning forward has ``theta_1 < 0``. Points follow by
walking the chain from the stance foot P0 = 0: knee ``P1 = l_leg e1``, hip ``P2 = P1 + l_thigh e2``,
swing knee ``P3 = P2 - l_thigh e4``, swing foot ``P4 = P3 - l_leg e5``. Because the legs are described
the same way on both sides, the heel-strike relabelling is a reversal of the coordinate order.

Equations of motion (Lagrange)
------------------------------
Every centre of mass is ``r_i = sum_j a_ij e(theta_j)`` with constant signed lengths ``a_ij``. With
``D_jk = sum_i m_i a_ij a_ik`` and ``c_j = sum_i m_i a_ij``:

    M_jk(q)  = D_jk cos(theta_j - theta_k) + delta_jk I_j
    h_j(q,qd) = sum_k D_jk sin(theta_j - theta_k) thetad_k^2 - g c_j sin(theta_j)
    M(q) qdd + h(q, qd) = B tau

Torques and joint angles
------------------------
Joint angles ``phi = A q`` (see :meth:`Gait.joint_angles`): stance ankle ``-theta_1`` (forward lean of
the stance leg, i.e. dorsiflexion), knee flexion ``theta_thigh - theta_leg`` (>= 0: not
hyperextended), hip flexion ``theta_thigh - theta_trunk``. Each torque ``tau_j`` is positive in the
direction of increasing ``phi_j`` and acts equal and opposite on the two links of its joint (hip
torques between trunk and thigh; the ankle torque between ground and stance leg), so by virtual work
``B = A^T``. Torques in N m.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import xp
from ..datafiles import field, load_data
from ..validation import check_finite_scalar
from .base import Model

#: Joint angles phi = A q (rows: stance ankle, stance knee, stance hip, swing hip, swing knee).
JOINT_MATRIX = np.array(
    [
        [-1.0, 0.0, 0.0, 0.0, 0.0],
        [-1.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, -1.0],
    ]
)
#: Generalized forces B tau of the joint torques (virtual work: B = A^T).
TORQUE_MATRIX = JOINT_MATRIX.T

_SEGMENT_FIELDS = {"m": "mass", "l": "length", "c": "com_from_proximal_joint", "I": "inertia"}


def _promote(*blocks):
    """NumPy blocks as CasADi constants when any block is symbolic (so rows combine)."""
    like = next((b for b in blocks if xp.is_symbolic(b)), None)
    if like is None:
        return blocks
    return tuple(b if xp.is_symbolic(b) else xp.constant(np.asarray(b, dtype=float), like) for b in blocks)


class Gait(Model):
    """Five-link planar walker in single stance (stance foot pinned at the origin).

    Parameters
    ----------
    data : dict, optional
        Contents of ``data/gait_5link.json``; read from the data directory when omitted.

    Notes
    -----
    Every method taking ``p`` uses ``self.parameters`` when ``p`` is None. Inputs ``q, qd, qdd, tau``
    are trajectory blocks of shape (5, K) (NumPy, complex allowed, or CasADi SX); outputs are blocks
    (or, for scalars per point, rows: (K,) in NumPy, (1, K) in CasADi).
    """

    name = "gait_5link"
    coordinate_names = ("theta_stance_leg", "theta_stance_thigh", "theta_trunk", "theta_swing_thigh", "theta_swing_leg")
    coordinate_units = ("rad",) * 5
    force_names = ("tau_stance_ankle", "tau_stance_knee", "tau_stance_hip", "tau_swing_hip", "tau_swing_knee")
    joint_angle_names = (
        "stance_ankle",
        "stance_knee_flexion",
        "stance_hip_flexion",
        "swing_hip_flexion",
        "swing_knee_flexion",
    )
    parameter_units = {
        "m_leg": "kg",
        "l_leg": "m",
        "c_leg": "m",
        "I_leg": "kg m^2",
        "m_thigh": "kg",
        "l_thigh": "m",
        "c_thigh": "m",
        "I_thigh": "kg m^2",
        "m_trunk": "kg",
        "c_trunk": "m",
        "I_trunk": "kg m^2",
        "g": "m/s^2",
    }

    def __init__(self, data: dict | None = None):
        data = load_data("gait_5link") if data is None else data
        src = "gait_5link data"
        params = {}
        for segment, keys in (("leg", "mlcI"), ("thigh", "mlcI"), ("trunk", "mcI")):
            for key in keys:
                params[f"{key}_{segment}"] = field(data, "segments", segment, _SEGMENT_FIELDS[key], source=src)
        params["g"] = field(data, "gravity", source=src)
        self.parameters = params
        limits = field(data, "torque_limits", source=src)
        #: Torque bounds |tau_j| <= torque_limits[j], N m, in the order of ``force_names``.
        self.torque_limits = np.array([float(limits[name[4:]]) for name in self.force_names])
        #: Step task (step_length m, step_time s, friction_coefficient, ...).
        self.task = dict(field(data, "task", source=src))
        #: Trunk length drawn by :meth:`joint_positions` (no dynamic role), m.
        self.trunk_display_length = float(field(data, "segments", "trunk", "display_length", source=src))
        self.validate()

    def validate(self) -> None:
        super().validate()
        for key in self.parameters:
            check_finite_scalar(f"parameter {key} of the gait model", self.parameters[key], positive=True)

    # -- geometry ---------------------------------------------------------------------------
    @staticmethod
    def _coefficients(p: Mapping):
        """Signed lengths a_ij of every centre of mass and of the swing foot: r = sum_j a_ij e_j."""
        ll, lt = p["l_leg"], p["l_thigh"]
        com = [
            [ll - p["c_leg"], 0, 0, 0, 0],
            [ll, lt - p["c_thigh"], 0, 0, 0],
            [ll, lt, p["c_trunk"], 0, 0],
            [ll, lt, 0, -p["c_thigh"], 0],
            [ll, lt, 0, -lt, -p["c_leg"]],
        ]
        foot = [ll, lt, 0, -lt, -ll]
        masses = [p["m_leg"], p["m_thigh"], p["m_trunk"], p["m_thigh"], p["m_leg"]]
        inertias = [p["I_leg"], p["I_thigh"], p["I_trunk"], p["I_thigh"], p["I_leg"]]
        return com, foot, masses, inertias

    def _lumped(self, p: Mapping):
        """D_jk = sum_i m_i a_ij a_ik, c_j = sum_i m_i a_ij, the inertias and the total mass."""
        com, _, masses, inertias = self._coefficients(p)
        D = [[sum(m * a[j] * a[k] for m, a in zip(masses, com)) for k in range(5)] for j in range(5)]
        c = [sum(m * a[j] for m, a in zip(masses, com)) for j in range(5)]
        return D, c, inertias, sum(masses)

    def _p(self, p):
        return self.parameters if p is None else p

    @staticmethod
    def _point(coeffs, q):
        """(x, y) rows of the point sum_j coeffs_j e(theta_j)."""
        x = sum(-a * xp.sin(q[j, :]) for j, a in enumerate(coeffs))
        y = sum(a * xp.cos(q[j, :]) for j, a in enumerate(coeffs))
        return x, y

    @staticmethod
    def _point_velocity(coeffs, q, qd):
        """(vx, vy) rows of the point sum_j coeffs_j e(theta_j) for a pinned stance foot."""
        vx = sum(-a * xp.cos(q[j, :]) * qd[j, :] for j, a in enumerate(coeffs))
        vy = sum(-a * xp.sin(q[j, :]) * qd[j, :] for j, a in enumerate(coeffs))
        return vx, vy

    def swing_foot_position(self, q, p=None):
        """Swing foot (x, y), block (2, K), m, relative to the stance foot."""
        _, foot, _, _ = self._coefficients(self._p(p))
        return xp.stack(list(self._point(foot, q)), like=q)

    def swing_foot_velocity(self, q, qd, p=None):
        """Swing foot velocity (vx, vy), block (2, K), m/s."""
        q, qd = _promote(q, qd)
        _, foot, _, _ = self._coefficients(self._p(p))
        return xp.stack(list(self._point_velocity(foot, q, qd)), like=q)

    def joint_positions(self, q, p=None) -> dict:
        """Points of the stick figure: name to block (2, K) of (x, y), m.

        Keys: ``stance_foot``, ``stance_knee``, ``hip``, ``trunk_top`` (drawn at
        :attr:`trunk_display_length`), ``swing_knee``, ``swing_foot``.
        """
        p = self._p(p)
        ll, lt = p["l_leg"], p["l_thigh"]
        chains = {
            "stance_foot": [0, 0, 0, 0, 0],
            "stance_knee": [ll, 0, 0, 0, 0],
            "hip": [ll, lt, 0, 0, 0],
            "trunk_top": [ll, lt, self.trunk_display_length, 0, 0],
            "swing_knee": [ll, lt, 0, -lt, 0],
            "swing_foot": [ll, lt, 0, -lt, -ll],
        }
        zero = 0 * q[0, :]
        return {
            name: xp.stack([x + zero, y + zero], like=q)
            for name, (x, y) in ((n, self._point(a, q)) for n, a in chains.items())
        }

    def joint_angles(self, q):
        """Joint angles phi = A q, block (5, K), rad, in the order of :attr:`joint_angle_names`.

        Stance ankle: forward lean of the stance leg (-theta_1); knees: flexion (>= 0 means not
        hyperextended); hips: flexion of the thigh relative to the trunk.
        """
        return xp.matvec(JOINT_MATRIX, q)

    # -- single-stance dynamics ---------------------------------------------------------------
    def mass_matrix(self, q, p=None):
        """Mass matrix as nested lists: ``M[j][k]`` is the row (K points) of entry (j, k), kg m^2.

        This is the format of :func:`dynopt_lite.xp.solve_points`; in NumPy ``np.array(M)`` has shape
        (5, 5, K).
        """
        D, _, inertias, _ = self._lumped(self._p(p))
        zero = 0 * q[0, :]
        return [
            [D[j][k] * xp.cos(q[j, :] - q[k, :]) if j != k else D[j][j] + inertias[j] + zero for k in range(5)]
            for j in range(5)
        ]

    def bias_forces(self, q, qd, p=None):
        """Coriolis, centrifugal and gravity terms h(q, qd), block (5, K), N m."""
        D, c, _, _ = self._lumped(self._p(p))
        g = self._p(p)["g"]
        rows = [
            sum(D[j][k] * xp.sin(q[j, :] - q[k, :]) * qd[k, :] ** 2 for k in range(5) if k != j)
            - g * c[j] * xp.sin(q[j, :])
            for j in range(5)
        ]
        return xp.stack(rows, like=q)

    @staticmethod
    def _times(M, qdd):
        return [sum(M[j][k] * qdd[k, :] for k in range(5)) for j in range(5)]

    def residual(self, t, q, qd, qdd, u, p):
        """M(q) qdd + h(q, qd) - B u, block (5, K), N m."""
        q, qd, qdd, u = _promote(q, qd, qdd, u)
        Mqdd = xp.stack(self._times(self.mass_matrix(q, p), qdd), like=q)
        return Mqdd + self.bias_forces(q, qd, p) - xp.matvec(TORQUE_MATRIX, u)

    def inverse_dynamics(self, q, qd, qdd, p=None):
        """Joint torques tau = B^-1 (M qdd + h), block (5, K), N m."""
        q, qd, qdd = _promote(q, qd, qdd)
        Mqdd = xp.stack(self._times(self.mass_matrix(q, p), qdd), like=q)
        return xp.matvec(np.linalg.inv(TORQUE_MATRIX), Mqdd + self.bias_forces(q, qd, p))

    def accelerations(self, q, qd, tau, p=None):
        """Forward dynamics qdd = M^-1 (B tau - h), block (5, K), rad/s^2."""
        q, qd, tau = _promote(q, qd, tau)
        rhs = xp.matvec(TORQUE_MATRIX, tau) - self.bias_forces(q, qd, p)
        return xp.solve_points(self.mass_matrix(q, p), rhs)

    def forward_dynamics(self, t, q, qd, u, p=None):
        """Forward dynamics with the :class:`Model` signature (``t`` unused); see :meth:`accelerations`."""
        return self.accelerations(q, qd, u, p)

    def stance_ground_force(self, q, qd, qdd, p=None):
        """Pin reaction on the stance foot (Fx, Fy), block (2, K), N.

        Newton's law for the whole body: F = sum_j c_j (thetadd_j e'_j - thetad_j^2 e_j) + (0, m g),
        with e'(theta) = (-cos theta, -sin theta).
        """
        q, qd, qdd = _promote(q, qd, qdd)
        p = self._p(p)
        _, c, _, mass = self._lumped(p)
        s, co = [xp.sin(q[j, :]) for j in range(5)], [xp.cos(q[j, :]) for j in range(5)]
        fx = sum(c[j] * (-co[j] * qdd[j, :] + s[j] * qd[j, :] ** 2) for j in range(5))
        fy = sum(c[j] * (-s[j] * qdd[j, :] - co[j] * qd[j, :] ** 2) for j in range(5)) + mass * p["g"]
        return xp.stack([fx, fy], like=q)

    # -- energy and momentum ------------------------------------------------------------------
    def total_energy(self, q, qd, p=None):
        """Kinetic plus potential energy (ground as datum), row of K values, J."""
        q, qd = _promote(q, qd)
        p = self._p(p)
        _, c, _, _ = self._lumped(p)
        kinetic = 0.5 * sum(qd[j, :] * Mq for j, Mq in enumerate(self._times(self.mass_matrix(q, p), qd)))
        return kinetic + p["g"] * sum(c[j] * xp.cos(q[j, :]) for j in range(5))

    def angular_momentum_about(self, point, q, qd, p=None, foot_velocity=None):
        """Angular momentum of the whole body about a fixed point, row of K values, kg m^2/s.

        Parameters
        ----------
        point : pair (x, y), m
            Scalars or rows, in the frame of the stance foot.
        q, qd : block (5, K)
        foot_velocity : pair (vx, vy), optional
            Velocity of the stance foot, m/s, for the floating (unpinned) model; zero when omitted.
        """
        q, qd = _promote(q, qd)
        com, _, masses, inertias = self._coefficients(self._p(p))
        vfx, vfy = (0, 0) if foot_velocity is None else foot_velocity
        total = 0
        for a, m, inertia, j in zip(com, masses, inertias, range(5)):
            x, y = self._point(a, q)
            vx, vy = self._point_velocity(a, q, qd)
            total = total + m * ((x - point[0]) * (vy + vfy) - (y - point[1]) * (vx + vfx)) + inertia * qd[j, :]
        return total

    # -- heel strike ------------------------------------------------------------------------
    @staticmethod
    def relabel(q):
        """Swap the roles of the legs: (theta_1, ..., theta_5) -> (theta_5, ..., theta_1).

        Works on angles and angular velocities alike (an involution).
        """
        return xp.stack([q[j, :] for j in reversed(range(5))], like=q)

    def impact_velocities(self, q, qd_minus, p=None):
        """Impulse-momentum solution of the floating (7-DOF) model at heel strike.

        Floating coordinates (x0, y0, theta_1..theta_5), x0, y0 the old stance foot. Before impact
        that foot is at rest, v- = (0, 0, qd_minus). A perfectly plastic, non-slipping impact at the
        swing foot (Jacobian J) gives

            [ M_f  -J^T ] [ v+     ]   [ M_f v- ]
            [ J     0   ] [ impulse ] = [   0    ]

        Returns
        -------
        qd_plus : block (5, K)
            Link angular velocities after impact, old labelling, rad/s.
        trailing_foot_velocity : block (2, K)
            Velocity of the old stance foot after impact, m/s (admissible if vy >= 0).
        impulse : block (2, K)
            Ground impulse on the new stance foot (x, y), N s.
        """
        q, qd_minus = _promote(q, qd_minus)
        p = self._p(p)
        _, foot, _, _ = self._coefficients(p)
        _, c, _, mass = self._lumped(p)
        M = self.mass_matrix(q, p)
        zero = 0 * q[0, :]
        s, co = [xp.sin(q[j, :]) for j in range(5)], [xp.cos(q[j, :]) for j in range(5)]
        # M_f = [[m I, G], [G^T, M]], G[:, j] = c_j e'_j; J = [I, foot_j e'_j]
        G = [[-c[j] * co[j] for j in range(5)], [-c[j] * s[j] for j in range(5)]]
        J = [[-foot[j] * co[j] for j in range(5)], [-foot[j] * s[j] for j in range(5)]]
        one, m_row = 1 + zero, mass + zero
        top = [[m_row, zero] + G[0] + [-one, zero], [zero, m_row] + G[1] + [zero, -one]]
        middle = [[G[0][j], G[1][j]] + M[j] + [-J[0][j], -J[1][j]] for j in range(5)]
        bottom = [[one, zero] + J[0] + [zero, zero], [zero, one] + J[1] + [zero, zero]]
        momentum = (
            [sum(G[r][j] * qd_minus[j, :] for j in range(5)) for r in range(2)]
            + self._times(M, qd_minus)
            + [zero, zero]
        )
        sol = xp.solve_points(top + middle + bottom, xp.stack(momentum, like=q))
        return sol[2:7, :], sol[0:2, :], sol[7:9, :]

    def heel_strike(self, q, qd_minus, p=None):
        """Heel-strike map with relabelling.

        Returns
        -------
        q_plus, qd_plus : block (5, K)
            State after impact in the new labelling (new stance foot at the origin).
        impulse : block (2, K)
            Ground impulse on the new stance foot, N s.
        """
        qd_plus, _, impulse = self.impact_velocities(q, qd_minus, p)
        return self.relabel(q), self.relabel(qd_plus), impulse
