"""The 9-DOF human arm of the benchmark ``docs/arm_9dof.md`` (right upper limb), as a serial chain.

Nine revolute joints (clavicle 2, shoulder 3, elbow 2, wrist 2) on a fixed torso; de Leva (1996)
segment data for a 75 kg male, read from ``data/arm_9dof.json``. World frame: x forward, y to the
subject's left, z up, origin at the sternoclavicular (SC) joint; gravity (0, 0, -9.81) m/s^2. A
carried load is a point mass at the grip point (the hand's centre of mass).

The rigid-body dynamics is written once, with :mod:`dynopt_lite.xp`, so that it runs on NumPy arrays
(complex input included, for complex-step differentiation) and on CasADi ``SX`` symbols. A 3-vector
is a list of 3 rows and a 3x3 rotation a list of 3 rows of 3 rows; a row is a scalar (input of shape
(9,)), a NumPy array of shape (K,) (input (9, K)) or a CasADi (1, K) row. Literal zeros of the
constant data are skipped (:func:`_mul`), which keeps the NumPy work and the SX graphs small.

Public functions (q, qd, qdd, tau of shape (9,) for one time point or (9, K) for K points; NumPy,
complex NumPy or CasADi (9, K) blocks; angles in rad, torques in N m, load_mass in kg)
------------------------------------------------------------------------------------------------
``inverse_dynamics(q, qd, qdd, load_mass=2.0, model=None)``
    Joint torques by recursive Newton-Euler, same shape as q.
``mass_matrix(q, load_mass=2.0, model=None)``
    (9, 9) for q of shape (9,), (9, 9, K) for (9, K); CasADi: (9, 9) for a (9, 1) column.
``bias_forces(q, qd, load_mass=2.0, model=None)``
    Coriolis, centrifugal and gravity torques h = inverse_dynamics(q, qd, 0), same shape as q.
``forward_dynamics(q, qd, tau, load_mass=2.0, model=None)``
    Accelerations qdd = M^-1 (tau - h), same shape as q.
``grip_position(q, model=None)``
    Grip point (hand centre of mass) in the world frame, m: (3,) or (3, K); CasADi (3, K).
``joint_positions(q, model=None)``
    SC, shoulder, elbow, wrist and grip points, m: (5, 3) or (5, 3, K); CasADi (15, K).
``potential_energy(q, load_mass=2.0, model=None)``
    Gravitational energy, J, zero at z = 0: shape () or (K,); CasADi (1, K).
``kinetic_energy(q, qd, load_mass=2.0, model=None)``
    Kinetic energy, J: shape () or (K,); CasADi (1, K).

``model`` is an :class:`Arm` (or an :class:`ArmData`) whose segment data are used; None means the
data file's.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import casadi as ca
import numpy as np

from .. import xp
from ..datafiles import field, load_data
from ..validation import check_finite_scalar
from .base import Model

N_JOINTS = 9


# -- segment data ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ArmData:
    """Kinematic and inertial data of the chain (SI). Joint i moves link i; link 0 is the torso.

    Attributes
    ----------
    joint_names : tuple of str
    origins, axes : tuple of 3-tuples
        Joint origin (m) and unit axis, in the parent link frame at q = 0.
    lower, upper, torque_limits : tuple of float
        Joint ranges (rad) and torque limits (N m).
    masses : tuple of float
        Link masses, kg (0 for the massless links 1, 3, 4, 6, 8).
    coms : tuple of 3-tuples
        Centres of mass in the link frame, m.
    inertias : tuple of 3-tuples
        Principal moments (Ixx, Iyy, Izz) about the centre of mass, link frame, kg m^2.
    gravity : 3-tuple
        Gravitational acceleration in the world frame, m/s^2.
    """

    joint_names: tuple
    origins: tuple
    axes: tuple
    lower: tuple
    upper: tuple
    torque_limits: tuple
    masses: tuple
    coms: tuple
    inertias: tuple
    gravity: tuple

    @classmethod
    def from_json(cls, raw: dict, source: str = "arm_9dof.json") -> ArmData:
        """Build the chain from the data file's dict; inertias I = m (r L)^2 from radii of gyration."""
        joints = field(raw, "joints", source=source)
        if len(joints) != N_JOINTS:
            raise ValueError(f"{source}: expected {N_JOINTS} joints, got {len(joints)}")
        axes = []
        for joint in joints:
            axis = tuple(float(a) for a in field(joint, "axis", "value", source=source))
            if abs(np.linalg.norm(axis) - 1.0) > 1e-12:
                raise ValueError(f"{source}: axis of joint {joint['name']!r} is not a unit vector: {axis}")
            axes.append(axis)
        masses, coms, inertias = [0.0] * N_JOINTS, [(0.0, 0.0, 0.0)] * N_JOINTS, [(0.0, 0.0, 0.0)] * N_JOINTS
        for link in field(raw, "links", source=source):
            i = int(field(link, "after_joint", source=source)) - 1
            m = check_finite_scalar(f"{source}: mass of {link['name']}", link["mass"]["value"], positive=True)
            L = float(field(link, "length", "value", source=source))
            masses[i] = m
            coms[i] = tuple(float(f) * L for f in field(link, "center_of_mass", "value", source=source))
            if "radii_of_gyration" in link:
                inertias[i] = tuple(m * (float(r) * L) ** 2 for r in link["radii_of_gyration"]["value"])
            else:
                inertias[i] = tuple(float(v) for v in field(link, "inertia", "value", source=source))

        def values(key, index=None):
            out = [field(j, key, "value", source=source) for j in joints]
            return tuple(float(v if index is None else v[index]) for v in out)

        return cls(
            joint_names=tuple(j["name"] for j in joints),
            origins=tuple(tuple(float(v) for v in j["origin"]["value"]) for j in joints),
            axes=tuple(axes),
            lower=values("range", 0),
            upper=values("range", 1),
            torque_limits=values("torque_limit"),
            masses=tuple(masses),
            coms=tuple(coms),
            inertias=tuple(inertias),
            gravity=tuple(float(g) for g in field(raw, "gravity", "value", source=source)),
        )


@lru_cache(maxsize=1)
def _default_data() -> ArmData:
    return ArmData.from_json(load_data("arm_9dof"))


def _data(model) -> ArmData:
    if model is None:
        return _default_data()
    return model if isinstance(model, ArmData) else model.data


# -- 3-vector algebra on rows (lists of 3 rows; rotations: lists of 3 lists of 3 rows) ----------
def _is(x, value) -> bool:
    """True when x is the literal Python float ``value`` (constant data, not an array or symbol)."""
    return type(x) is float and x == value


def _mul(a, b):
    """a * b, skipping literal zeros and ones."""
    if type(a) is float:
        if a == 0.0:
            return 0.0
        if a == 1.0:
            return b
    if type(b) is float:
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
    return a * b


def _plus(a, b):
    if type(a) is float and a == 0.0:
        return b
    if type(b) is float and b == 0.0:
        return a
    return a + b


def _minus(a, b):
    if type(b) is float and b == 0.0:
        return a
    if type(a) is float and a == 0.0:
        return -b
    return a - b


def _is_zero(a) -> bool:
    """True for a vector of literal zeros."""
    return all(type(x) is float and x == 0.0 for x in a)


def _dot(a, b):
    total = 0.0
    for x, y in zip(a, b):
        total = _plus(total, _mul(x, y))
    return total


def _add(a, b):
    return [_plus(x, y) for x, y in zip(a, b)]


def _sub(a, b):
    return [_minus(x, y) for x, y in zip(a, b)]


def _scale(s, a):
    return [_mul(s, x) for x in a]


def _cross(a, b):
    if _is_zero(a) or _is_zero(b):
        return [0.0, 0.0, 0.0]
    return [
        _minus(_mul(a[1], b[2]), _mul(a[2], b[1])),
        _minus(_mul(a[2], b[0]), _mul(a[0], b[2])),
        _minus(_mul(a[0], b[1]), _mul(a[1], b[0])),
    ]


def _matvec(R, v):
    return [_dot(row, v) for row in R]


def _tmatvec(R, v):
    """R^T v."""
    return [_dot((R[0][j], R[1][j], R[2][j]), v) for j in range(3)]


def _matmul(A, B):
    return [[_dot(A[i], (B[0][j], B[1][j], B[2][j])) for j in range(3)] for i in range(3)]


def _rotation(axis, angle):
    """Rotation by ``angle`` about the constant unit ``axis`` (Rodrigues):
    R = cos I + sin [axis]x + (1 - cos) axis axis^T."""
    c, s = xp.cos(angle), xp.sin(angle)
    v = 1.0 - c
    x, y, z = axis
    skew = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
    return [
        [_plus(_plus(_mul(float(i == j), c), _mul(skew[i][j], s)), _mul(axis[i] * axis[j], v)) for j in range(3)]
        for i in range(3)
    ]


# -- the chain ---------------------------------------------------------------------------------
class _Frame(NamedTuple):
    R: list  # rotation link frame -> world
    o: list  # joint origin (world, m)
    z: list  # joint axis (world)
    c: list  # link centre of mass (world, m)


def _kinematics(arm: ArmData, q) -> list[_Frame]:
    """World pose of every link: R_i = R_{i-1} Rot(a_i, q_i), o_i = o_{i-1} + R_{i-1} p_i."""
    R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    o = [0.0, 0.0, 0.0]
    frames = []
    for i in range(N_JOINTS):
        o = _add(o, _matvec(R, arm.origins[i]))
        z = _matvec(R, arm.axes[i])
        R = _matmul(R, _rotation(arm.axes[i], q[i]))
        frames.append(_Frame(R, o, z, _add(o, _matvec(R, arm.coms[i]))))
    return frames


def _masses(arm: ArmData, load_mass) -> list:
    """Link masses with the load added to the hand (a point mass at the hand's centre of mass)."""
    return list(arm.masses[:-1]) + [_plus(arm.masses[-1], load_mass)]


def _rnea(arm: ArmData, frames, qd, qdd, masses, gravity) -> list:
    """Joint torques by recursive Newton-Euler, vectors in world coordinates.

    Forward pass: angular velocity w, angular acceleration alpha and the acceleration of each joint
    origin (the base is given -gravity, so every link feels gravity). Backward pass: force f and
    moment n (about the joint origin) transmitted by each joint; tau_i = z_i . n_i.
    """
    w, alpha, acc = [0.0] * 3, [0.0] * 3, [-g for g in gravity]
    forces, moments = [], []
    o_prev = [0.0] * 3
    for i, fr in enumerate(frames):
        r = _sub(fr.o, o_prev)  # fixed in the parent link
        acc = _add(acc, _add(_cross(alpha, r), _cross(w, _cross(w, r))))
        spin = _scale(qd[i], fr.z)
        alpha = _add(alpha, _add(_scale(qdd[i], fr.z), _cross(w, spin)))
        w = _add(w, spin)
        o_prev = fr.o
        if _is(masses[i], 0):
            forces.append([0.0] * 3)
            moments.append([0.0] * 3)
            continue
        d = _sub(fr.c, fr.o)
        a_c = _add(acc, _add(_cross(alpha, d), _cross(w, _cross(w, d))))
        F = _scale(masses[i], a_c)  # Newton
        I = arm.inertias[i]
        w_l, alpha_l = _tmatvec(fr.R, w), _tmatvec(fr.R, alpha)
        Iw_l = [_mul(Ik, wk) for Ik, wk in zip(I, w_l)]
        N_l = _add([_mul(Ik, ak) for Ik, ak in zip(I, alpha_l)], _cross(w_l, Iw_l))  # Euler
        forces.append(F)
        moments.append(_add(_matvec(fr.R, N_l), _cross(d, F)))
    tau = [0.0] * N_JOINTS
    f, n, o_next = [0.0] * 3, [0.0] * 3, frames[-1].o
    for i in reversed(range(N_JOINTS)):
        n = _add(_add(moments[i], n), _cross(_sub(o_next, frames[i].o), f))
        f = _add(forces[i], f)
        o_next = frames[i].o
        tau[i] = _dot(frames[i].z, n)
    return tau


def _mass_rows(arm: ArmData, frames, masses, like, symbolic):
    """Mass matrix by inverse dynamics with qd = 0, no gravity and qdd = e_j for column j.

    NumPy: the nine unit accelerations are batched along a new leading axis, so one pass gives
    ``M[i]`` = torque i for every j: an array (9, 9) or (9, 9, K). CasADi: nine passes, and the
    result is a nested list ``M[i][j]`` of rows.
    """
    zeros, no_gravity = [0.0] * N_JOINTS, (0.0, 0.0, 0.0)
    if not symbolic:
        units = np.eye(N_JOINTS).reshape((N_JOINTS, N_JOINTS) + (1,) * (like.ndim - 1))
        return _stack(_rnea(arm, frames, zeros, list(units), masses, no_gravity), like, False)
    columns = [
        _rnea(arm, frames, zeros, [float(i == j) for i in range(N_JOINTS)], masses, no_gravity) for j in range(N_JOINTS)
    ]
    return [[columns[j][i] for j in range(N_JOINTS)] for i in range(N_JOINTS)]


# -- array plumbing ----------------------------------------------------------------------------
def _inputs(arrays, load_mass):
    """Check shapes; with any symbol around, turn NumPy inputs into CasADi (9, K) blocks."""
    symbolic = xp.is_symbolic(load_mass, *arrays) or any(isinstance(a, ca.DM) for a in arrays)
    out = []
    for a in arrays:
        if symbolic and not xp.is_symbolic(a):
            a = ca.DM(np.reshape(np.asarray(a, dtype=float), (N_JOINTS, -1), order="F"))
        elif not symbolic:
            a = np.asarray(a)
        if len(a.shape) not in (1, 2) or a.shape[0] != N_JOINTS:
            raise ValueError(f"arm inputs must have shape (9,) or (9, K); got shape {a.shape}")
        if out and a.shape != out[0].shape:
            raise ValueError(f"arm inputs must have equal shapes; got {out[0].shape} and {a.shape}")
        out.append(a)
    return out, symbolic


def _rows(a) -> list:
    return [a[i, :] for i in range(N_JOINTS)] if xp.is_symbolic(a) or isinstance(a, ca.DM) else list(a)


def _stack(rows, like, symbolic):
    """Rows (literal floats, arrays or (1, K) symbols) into one array: row i of the result is rows[i]
    broadcast to the trailing shape of ``like`` (NumPy) or to (1, K) (CasADi)."""
    if symbolic:
        zero = ca.DM.zeros(1, like.shape[1])
        return ca.vertcat(*[zero + r for r in rows])
    shape = np.broadcast_shapes(like.shape[1:], *[np.shape(r) for r in rows])
    out = np.empty((len(rows),) + shape, dtype=np.result_type(like, *rows))
    for i, r in enumerate(rows):
        out[i] = r
    return out


# -- public functions --------------------------------------------------------------------------
def inverse_dynamics(q, qd, qdd, load_mass=2.0, model=None):
    """Joint torques (N m) that produce the accelerations ``qdd``, by recursive Newton-Euler.

    Parameters
    ----------
    q, qd, qdd : array (9,) or (9, K), or CasADi block (9, K)
        Joint angles (rad), rates (rad/s) and accelerations (rad/s^2).
    load_mass : float or symbol
        Point mass at the grip point, kg.
    model : Arm or ArmData, optional

    Returns
    -------
    tau : same shape as q
    """
    arm = _data(model)
    (q, qd, qdd), symbolic = _inputs((q, qd, qdd), load_mass)
    frames = _kinematics(arm, _rows(q))
    tau = _rnea(arm, frames, _rows(qd), _rows(qdd), _masses(arm, load_mass), arm.gravity)
    return _stack(tau, q, symbolic)


def bias_forces(q, qd, load_mass=2.0, model=None):
    """Coriolis, centrifugal and gravity torques h(q, qd) = inverse_dynamics(q, qd, 0), N m."""
    arm = _data(model)
    (q, qd), symbolic = _inputs((q, qd), load_mass)
    frames = _kinematics(arm, _rows(q))
    tau = _rnea(arm, frames, _rows(qd), [0.0] * N_JOINTS, _masses(arm, load_mass), arm.gravity)
    return _stack(tau, q, symbolic)


def mass_matrix(q, load_mass=2.0, model=None):
    """Joint-space mass matrix, kg m^2: (9, 9) for q (9,), (9, 9, K) for q (9, K).

    Column j is the inverse dynamics with zero velocity, unit acceleration of joint j and no gravity.
    Symbolic q must be a single (9, 1) column.
    """
    arm = _data(model)
    (q,), symbolic = _inputs((q,), load_mass)
    if symbolic and q.shape[1] != 1:
        raise ValueError(f"symbolic mass_matrix needs a (9, 1) column; got shape {q.shape}")
    M = _mass_rows(arm, _kinematics(arm, _rows(q)), _masses(arm, load_mass), q, symbolic)
    if symbolic:
        return ca.horzcat(*[_stack([M[i][j] for i in range(N_JOINTS)], q, True) for j in range(N_JOINTS)])
    return M


def forward_dynamics(q, qd, tau, load_mass=2.0, model=None):
    """Joint accelerations qdd = M(q)^-1 (tau - h(q, qd)), rad/s^2, same shape as q."""
    arm = _data(model)
    (q, qd, tau), symbolic = _inputs((q, qd, tau), load_mass)
    frames = _kinematics(arm, _rows(q))
    masses = _masses(arm, load_mass)
    h = _rnea(arm, frames, _rows(qd), [0.0] * N_JOINTS, masses, arm.gravity)
    rhs = _stack([_minus(t, hi) for t, hi in zip(_rows(tau), h)], q, symbolic)
    M = _mass_rows(arm, frames, masses, q, symbolic)
    if symbolic:
        return xp.solve_points(M, rhs)
    if q.ndim == 1:
        return np.linalg.solve(M, rhs)
    return np.linalg.solve(np.moveaxis(M, -1, 0), rhs.T[:, :, None])[:, :, 0].T


def grip_position(q, model=None):
    """Grip point (the hand's centre of mass) in the world frame, m: (3,) or (3, K)."""
    arm = _data(model)
    (q,), symbolic = _inputs((q,), 0.0)
    return _stack(_kinematics(arm, _rows(q))[-1].c, q, symbolic)


def joint_positions(q, model=None):
    """SC, shoulder, elbow, wrist and grip points (world, m) for stick figures: (5, 3) or (5, 3, K)."""
    arm = _data(model)
    (q,), symbolic = _inputs((q,), 0.0)
    frames = _kinematics(arm, _rows(q))
    points = [frames[0].o, frames[2].o, frames[5].o, frames[7].o, frames[8].c]
    blocks = [_stack(p, q, symbolic) for p in points]
    return ca.vertcat(*blocks) if symbolic else np.stack(blocks)


def potential_energy(q, load_mass=2.0, model=None):
    """Gravitational potential energy -sum m_i g . c_i, J (zero at the SC height): () or (K,)."""
    arm = _data(model)
    (q,), symbolic = _inputs((q,), load_mass)
    frames = _kinematics(arm, _rows(q))
    V = 0.0
    for m, fr in zip(_masses(arm, load_mass), frames):
        V = _minus(V, _mul(m, _dot(arm.gravity, fr.c)))
    out = _stack([V], q, symbolic)
    return out if symbolic else out[0]


def kinetic_energy(q, qd, load_mass=2.0, model=None):
    """Kinetic energy sum (m_i |v_i|^2 + w_i . I_i w_i) / 2 of the links, J: () or (K,)."""
    arm = _data(model)
    (q, qd), symbolic = _inputs((q, qd), load_mass)
    frames = _kinematics(arm, _rows(q))
    w, v, o_prev, T = [0.0] * 3, [0.0] * 3, [0.0] * 3, 0.0
    for m, I, fr, rate in zip(_masses(arm, load_mass), arm.inertias, frames, _rows(qd)):
        v = _add(v, _cross(w, _sub(fr.o, o_prev)))  # joint origin, moved by the parent
        w = _add(w, _scale(rate, fr.z))
        o_prev = fr.o
        if _is(m, 0):
            continue
        v_c = _add(v, _cross(w, _sub(fr.c, fr.o)))
        w_l = _tmatvec(fr.R, w)
        T = _plus(T, 0.5 * _plus(_mul(m, _dot(v_c, v_c)), _dot([_mul(Ik, wk) for Ik, wk in zip(I, w_l)], w_l)))
    out = _stack([T], q, symbolic)
    return out if symbolic else out[0]


# -- the Model ---------------------------------------------------------------------------------
class Arm(Model):
    """The 9-DOF arm: residual R = tau_ID(q, qd, qdd; load_mass) - u, with u the nine joint torques.

    Parameters
    ----------
    load_mass : float, optional
        Point mass at the grip point, kg (default: the task's 2.0 kg).

    Attributes
    ----------
    data : ArmData
        Segment data from ``data/arm_9dof.json``.
    lower, upper, torque_limits : ndarray, shape (9,)
        Joint ranges (rad) and torque limits (N m).
    task : dict
        The lifting task in SI: ``duration``, ``q_initial``, ``qd_initial``, ``qd_final``,
        ``load_mass``, ``grip_target``, ``torque_weight``, ``acceleration_weight``.
    """

    name = "arm_9dof"
    parameter_units = {"load_mass": "kg"}

    def __init__(self, load_mass: float | None = None):
        raw = load_data("arm_9dof")
        self.data = ArmData.from_json(raw)
        task = field(raw, "task")
        self.task = {
            key: np.array(task[key]["value"], dtype=float)
            if isinstance(task[key]["value"], list)
            else float(task[key]["value"])
            for key in ("duration", "q_initial", "qd_initial", "qd_final", "load_mass", "grip_target")
        }
        self.task["torque_weight"] = float(field(task, "cost", "torque_weight", "value"))
        self.task["acceleration_weight"] = float(field(task, "cost", "acceleration_weight", "value"))
        self.coordinate_names = self.data.joint_names
        self.coordinate_units = ("rad",) * N_JOINTS
        self.force_names = tuple(f"tau_{name}" for name in self.data.joint_names)
        self.lower, self.upper = np.array(self.data.lower), np.array(self.data.upper)
        self.torque_limits = np.array(self.data.torque_limits)
        self.parameters = {"load_mass": self.task["load_mass"] if load_mass is None else load_mass}
        self.validate()

    def validate(self) -> None:
        super().validate()
        check_finite_scalar("parameter load_mass of the arm", self.parameters["load_mass"], nonnegative=True)

    def residual(self, t, q, qd, qdd, u, p):
        return inverse_dynamics(q, qd, qdd, p["load_mass"], model=self) - u

    def forward_dynamics(self, t, q, qd, u, p):
        """qdd from one kinematics pass, the bias torques and nine mass-matrix columns."""
        return forward_dynamics(q, qd, u, p["load_mass"], model=self)
