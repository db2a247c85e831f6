"""The 9-DOF arm: data file, kinematics by hand, mass matrix, dynamics identities, energy, backends."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynopt_lite.datafiles import load_data
from dynopt_lite.models import Model
from dynopt_lite.models.arm import (
    Arm,
    bias_forces,
    forward_dynamics,
    grip_position,
    inverse_dynamics,
    joint_positions,
    kinetic_energy,
    mass_matrix,
    potential_energy,
)

RNG = np.random.default_rng(11)
L_UA, L_FA, D_GRIP = 0.2817, 0.2689, 0.79 * 0.0862  # upper arm, forearm, wrist to grip (m)
L_ARM = L_UA + L_FA + D_GRIP
G = 9.81


@pytest.fixture(scope="module")
def arm():
    return Arm()


def random_states(K, scale=1.0):
    """Random poses inside the joint ranges, and random rates and accelerations, each (9, K)."""
    data = Arm().data
    q = RNG.uniform(np.array(data.lower)[:, None], np.array(data.upper)[:, None], (9, K))
    return q, scale * RNG.standard_normal((9, K)), scale * RNG.standard_normal((9, K))


def pose(**angles):
    """q with the named joints set (all others 0)."""
    q = np.zeros(9)
    for name, value in angles.items():
        q[Arm().coordinate_names.index(name)] = value
    return q


# -- data file and model interface ---------------------------------------------------------------
def test_data_file_values():
    raw = load_data("arm_9dof")
    M = raw["body_mass"]["value"]
    for link in raw["links"]:
        if "fraction_of_body_mass" in link["mass"]:
            assert link["mass"]["value"] == pytest.approx(link["mass"]["fraction_of_body_mass"] * M, rel=1e-12)
    data = Arm().data
    assert data.masses == pytest.approx([0, 0.5, 0, 0, 2.0325, 0, 1.2150, 0, 0.4575])
    assert data.inertias[4] == pytest.approx([2.0325 * (r * L_UA) ** 2 for r in (0.285, 0.269, 0.158)])
    assert data.inertias[1] == pytest.approx([0.5 * 0.17**2 / 12, 1e-4, 0.5 * 0.17**2 / 12])
    assert data.coms[8] == pytest.approx([0, 0, -D_GRIP])
    assert data.gravity == (0.0, 0.0, -9.81)


def test_model_interface(arm):
    assert arm.n == 9 and arm.nu == 9
    assert arm.coordinate_names[5] == "elbow_flexion" and arm.force_names[5] == "tau_elbow_flexion"
    assert arm.parameters == {"load_mass": 2.0}
    assert arm.task["duration"] == 1.0 and arm.task["q_initial"][5] == 0.2
    assert np.allclose(arm.task["grip_target"], [0.45, -0.20, 0.25])
    assert arm.torque_limits[0] == 100 and arm.lower[5] == 0.0 and arm.upper[2] == 3.05
    heavy = arm.with_parameters(load_mass=5.0)
    q, qd, qdd = random_states(3)
    u = np.zeros((9, 3))
    assert np.allclose(heavy.residual(None, q, qd, qdd, u, heavy.parameters), inverse_dynamics(q, qd, qdd, 5.0))
    with pytest.raises(ValueError, match="load_mass"):
        arm.with_parameters(load_mass=-1.0)
    with pytest.raises(ValueError, match=r"\(9,\) or \(9, K\)"):
        grip_position(np.zeros(8))


def test_shapes():
    q, qd, qdd = random_states(4)
    assert inverse_dynamics(q[:, 0], qd[:, 0], qdd[:, 0]).shape == (9,)
    assert inverse_dynamics(q, qd, qdd).shape == (9, 4)
    assert mass_matrix(q[:, 0]).shape == (9, 9) and mass_matrix(q).shape == (9, 9, 4)
    assert forward_dynamics(q, qd, qdd).shape == (9, 4)
    assert grip_position(q[:, 0]).shape == (3,) and grip_position(q).shape == (3, 4)
    assert joint_positions(q[:, 0]).shape == (5, 3) and joint_positions(q).shape == (5, 3, 4)
    assert np.shape(potential_energy(q[:, 0])) == () and kinetic_energy(q, qd).shape == (4,)


# -- kinematics by hand --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "angles, expected",
    [
        ({}, (0, -0.17, -L_ARM)),
        ({"shoulder_flexion": np.pi / 2}, (L_ARM, -0.17, 0)),  # arm forward along +x
        ({"shoulder_abduction": np.pi / 2}, (0, -0.17 - L_ARM, 0)),  # arm out to the right (-y)
        ({"elbow_flexion": np.pi / 2}, (L_FA + D_GRIP, -0.17, -L_UA)),  # forearm forward
        (
            {"elbow_flexion": np.pi / 2, "humeral_rotation": np.pi / 2},  # internal rotation: across
            (0, -0.17 + L_FA + D_GRIP, -L_UA),
        ),  # the body (+y)
        ({"wrist_flexion": np.pi / 2}, (0, -0.17 + D_GRIP, -L_UA - L_FA)),  # toward the palm (medial)
        ({"wrist_radial_deviation": np.pi / 2}, (D_GRIP, -0.17, -L_UA - L_FA)),  # toward the thumb (forward)
        (
            {"wrist_flexion": np.pi / 2, "forearm_rotation": np.pi / 2},  # pronated: palm backward
            (-D_GRIP, -0.17, -L_UA - L_FA),
        ),
        (
            {"clavicle_elevation": 0.5},
            (0, -0.17 * np.cos(0.5) - L_ARM * np.sin(0.5), 0.17 * np.sin(0.5) - L_ARM * np.cos(0.5)),
        ),
    ],
)
def test_grip_position_by_hand(angles, expected):
    assert grip_position(pose(**angles)) == pytest.approx(expected, abs=1e-14)


def test_joint_positions_by_hand():
    P = joint_positions(np.zeros(9))
    assert P == pytest.approx(
        np.array([[0, 0, 0], [0, -0.17, 0], [0, -0.17, -L_UA], [0, -0.17, -L_UA - L_FA], [0, -0.17, -L_ARM]]), abs=1e-15
    )
    shoulder = lambda **a: joint_positions(pose(**a))[1]
    assert shoulder(clavicle_elevation=0.4) == pytest.approx([0, -0.17 * np.cos(0.4), 0.17 * np.sin(0.4)])
    assert shoulder(clavicle_protraction=0.3) == pytest.approx([0.17 * np.sin(0.3), -0.17 * np.cos(0.3), 0])
    q, _, _ = random_states(5)
    assert np.allclose(joint_positions(q)[-1], grip_position(q), atol=1e-15)


# -- dynamics ------------------------------------------------------------------------------------
def test_mass_matrix_symmetric_positive_definite():
    q, _, _ = random_states(20)
    M = mass_matrix(q, load_mass=2.0)
    for k in range(q.shape[1]):
        Mk = M[:, :, k]
        assert np.allclose(Mk, Mk.T, rtol=0, atol=1e-14)
        assert np.linalg.eigvalsh(Mk).min() > 0
        assert np.array_equal(Mk, mass_matrix(q[:, k]))  # vectorized = pointwise


def test_inverse_dynamics_is_mass_matrix_plus_bias():
    q, qd, qdd = random_states(10)
    M, h = mass_matrix(q, 1.5), bias_forces(q, qd, 1.5)
    assert np.allclose(inverse_dynamics(q, qd, qdd, 1.5), np.einsum("ijk,jk->ik", M, qdd) + h, rtol=1e-12, atol=1e-12)


def test_forward_dynamics_inverts_inverse_dynamics(arm):
    q, qd, tau = random_states(6, scale=3.0)
    qdd = forward_dynamics(q, qd, tau)
    assert np.allclose(inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-10)
    t, p = np.zeros(6), arm.parameters  # same as the base class
    assert np.allclose(arm.forward_dynamics(t, q, qd, tau, p), Model.forward_dynamics(arm, t, q, qd, tau, p))


def test_kinetic_energy_is_quadratic_form():
    q, qd, _ = random_states(8)
    M = mass_matrix(q, 0.7)
    assert np.allclose(kinetic_energy(q, qd, 0.7), 0.5 * np.einsum("ik,ijk,jk->k", qd, M, qd), rtol=1e-12)


def test_gravity_torques_are_gradient_of_potential_energy():
    q, _, _ = random_states(3)
    zero = np.zeros_like(q)
    tau_g = inverse_dynamics(q, zero, zero, 2.0)
    h = 1e-6
    grad = np.array(
        [
            (potential_energy(q + h * e[:, None], 2.0) - potential_energy(q - h * e[:, None], 2.0)) / (2 * h)
            for e in np.eye(9)
        ]
    )
    assert np.allclose(tau_g, grad, rtol=1e-6, atol=1e-7)


def test_gravity_torques_by_hand():
    tau = inverse_dynamics(np.zeros(9), np.zeros(9), np.zeros(9), 2.0)
    arm_mass = 2.0325 + 1.2150 + 0.4575 + 2.0  # hangs 0.17 m out from the SC
    assert tau[0] == pytest.approx(G * (0.5 * 0.085 + arm_mass * 0.17), rel=1e-12)
    assert tau[1:] == pytest.approx(np.zeros(8), abs=1e-12)  # everything else hangs plumb
    tau = inverse_dynamics(pose(shoulder_flexion=np.pi / 2), np.zeros(9), np.zeros(9), 2.0)
    moment = 2.0325 * 0.5772 * L_UA + 1.2150 * (L_UA + 0.4574 * L_FA) + (0.4575 + 2.0) * L_ARM
    assert tau[2] == pytest.approx(G * moment, rel=1e-12)  # horizontal arm, held up


def test_energy_conserved_unforced(arm):
    """Free motion (tau = 0) from a non-trivial pose: T + V constant. The right-hand side is the same
    xp code compiled by CasADi (a Python NumPy evaluation is ~1 ms, and this chaotic 9-link pendulum
    needs ~4000); the next test ties the two backends together."""
    q, qd = ca.SX.sym("q", 9), ca.SX.sym("qd", 9)
    f = ca.Function("f", [q, qd], [forward_dynamics(q, qd, ca.DM.zeros(9, 1), 2.0)])
    q0 = np.array([0.2, -0.1, 0.5, 0.3, -0.4, 0.8, 0.5, -0.3, 0.1])
    qd0 = np.full(9, 0.3)

    def rhs(t, y):
        return np.concatenate([y[9:], np.asarray(f(y[:9], y[9:])).ravel()])

    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-10, atol=1e-10)
    assert sol.success
    Q, QD = sol.y[:9], sol.y[9:]
    assert np.ptp(Q, axis=1).min() > 0.5  # every joint moves
    E = kinetic_energy(Q, QD, 2.0) + potential_energy(Q, 2.0)
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-6
    # the NumPy forward dynamics gives the same accelerations along the way (M is ill-conditioned
    # here, cond up to ~1e5, and CasADi's symbolic solve does not pivot: compare loosely)
    k = slice(None, None, 25)
    qdd = forward_dynamics(Q[:, k], QD[:, k], np.zeros_like(Q[:, k]), 2.0)
    qdd_casadi = np.hstack([np.asarray(f(qj, qdj)) for qj, qdj in zip(Q[:, k].T, QD[:, k].T)])
    assert np.allclose(qdd, qdd_casadi, rtol=1e-6, atol=1e-6 * np.abs(qdd).max())


# -- backends ------------------------------------------------------------------------------------
def test_residual_on_casadi_symbols_matches_numpy(arm):
    K = 3
    q, qd, qdd, u = (ca.SX.sym(name, 9, K) for name in ("q", "qd", "qdd", "u"))
    m = ca.SX.sym("m")
    r = arm.residual(np.zeros(K), q, qd, qdd, u, {"load_mass": m})
    assert isinstance(r, ca.SX) and r.shape == (9, K)
    f = ca.Function("r", [q, qd, qdd, u, m], [r, grip_position(q)])
    for _ in range(3):
        Q, QD, QDD = random_states(K)
        U = RNG.standard_normal((9, K))
        r_num, grip = f(Q, QD, QDD, U, 1.7)
        assert np.allclose(
            np.asarray(r_num), arm.residual(None, Q, QD, QDD, U, {"load_mass": 1.7}), rtol=1e-12, atol=1e-12
        )
        assert np.allclose(np.asarray(grip), grip_position(Q), rtol=0, atol=1e-14)
    q1 = ca.SX.sym("q1", 9)
    Mf = ca.Function("M", [q1], [mass_matrix(q1, 2.0)])
    assert np.allclose(np.asarray(Mf(Q[:, 0])), mass_matrix(Q[:, 0], 2.0), rtol=0, atol=1e-14)
    fd = ca.Function("fd", [q, qd, u, m], [arm.forward_dynamics(None, q, qd, u, {"load_mass": m})])
    assert np.allclose(np.asarray(fd(Q, QD, U, 1.7)), forward_dynamics(Q, QD, U, 1.7), rtol=1e-8, atol=1e-8)


def test_complex_step_matches_finite_differences(arm):
    q, qd, qdd = random_states(4)
    u = RNG.standard_normal((9, 4))
    dq, dqd = RNG.standard_normal((9, 4)), RNG.standard_normal((9, 4))
    p = arm.parameters
    R = lambda s: arm.residual(None, q + s * dq, qd + s * dqd, qdd, u, p)
    h = 1e-30
    d_complex = R(1j * h).imag / h
    eps = 1e-6
    d_central = (R(eps) - R(-eps)) / (2 * eps)
    assert np.iscomplexobj(R(1j * h))
    assert np.allclose(d_complex, d_central, rtol=1e-6, atol=1e-6 * np.abs(d_complex).max())
