"""Model identities of the planar five-link walker (benchmark gait_5link)."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynopt_lite.models.gait import Gait

K = 6


@pytest.fixture(scope="module")
def model():
    return Gait()


@pytest.fixture
def state():
    rng = np.random.default_rng(7)
    q = rng.uniform(-0.8, 0.8, size=(5, K))
    qd = rng.uniform(-3.0, 3.0, size=(5, K))
    qdd = rng.uniform(-10.0, 10.0, size=(5, K))
    tau = rng.uniform(-100.0, 100.0, size=(5, K))
    return q, qd, qdd, tau


def step_configuration(model, alpha=0.3, knee=0.1):
    """Heel strike: both feet on the ground, straight trailing (stance) leg, leading knee bent by ``knee``."""
    p = model.parameters
    q = np.array([-alpha, -alpha, 0.05, alpha, alpha - knee])[:, None]
    for _ in range(30):  # Newton on the swing thigh angle: foot at y = 0
        y = model.swing_foot_position(q)[1, 0]
        q[3] -= y / (p["l_thigh"] * np.sin(q[3, 0]))  # dy/dtheta_4 = l_thigh sin(theta_4)
    return q


def com_positions_from_joints(model, q):
    """Centres of mass (list of (2, K)) from the stick-figure points: independent of the Lagrangian."""
    p, P = model.parameters, model.joint_positions(q)
    along = lambda a, b, d, length: a + d / length * (b - a)
    ll, lt = p["l_leg"], p["l_thigh"]
    trunk_dir = (P["trunk_top"] - P["hip"]) / model.trunk_display_length
    return [
        along(P["stance_knee"], P["stance_foot"], p["c_leg"], ll),
        along(P["hip"], P["stance_knee"], p["c_thigh"], lt),
        P["hip"] + p["c_trunk"] * trunk_dir,
        along(P["hip"], P["swing_knee"], p["c_thigh"], lt),
        along(P["swing_knee"], P["swing_foot"], p["c_leg"], ll),
    ]


def momentum_from_links(model, point, q, qd, foot_velocity=(0.0, 0.0)):
    """Linear and angular momentum (about ``point``) from link positions and velocities.

    Velocities by complex step of the positions along qd, plus the stance-foot velocity of the
    floating model.
    """
    p = model.parameters
    masses = [p["m_leg"], p["m_thigh"], p["m_trunk"], p["m_thigh"], p["m_leg"]]
    inertias = [p["I_leg"], p["I_thigh"], p["I_trunk"], p["I_thigh"], p["I_leg"]]
    h = 1e-30
    r = com_positions_from_joints(model, q)
    v = [
        np.imag(c) / h + np.asarray(foot_velocity).reshape(2, 1)
        for c in com_positions_from_joints(model, q + 1j * h * qd)
    ]
    linear = sum(m * vi for m, vi in zip(masses, v))
    angular = sum(m * ((ri[0] - point[0]) * vi[1] - (ri[1] - point[1]) * vi[0]) for m, ri, vi in zip(masses, r, v))
    angular = angular + sum(I * qd[j] for j, I in enumerate(inertias))  # noqa: E741 (the report's I)
    return linear, angular


def test_data_file_values(model):
    p = model.parameters
    assert p["m_trunk"] + 2 * p["m_thigh"] + 2 * p["m_leg"] == pytest.approx(75.0)
    assert model.torque_limits.tolist() == [150, 250, 250, 250, 250]
    assert model.task["step_length"] == 0.6 and model.task["step_time"] == 0.5
    assert model.task["friction_coefficient"] == 0.8


def test_mass_matrix_symmetric_positive_definite(model, state):
    q = state[0]
    M = np.moveaxis(np.array(model.mass_matrix(q)), -1, 0)  # (K, 5, 5)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_inverse_dynamics_matches_forward_dynamics(model, state):
    q, qd, qdd, tau = state
    np.testing.assert_allclose(
        model.accelerations(q, qd, model.inverse_dynamics(q, qd, qdd)), qdd, rtol=1e-10, atol=1e-9
    )
    np.testing.assert_allclose(
        model.inverse_dynamics(q, qd, model.forward_dynamics(0, q, qd, tau)), tau, rtol=1e-10, atol=1e-9
    )
    # the generic base-class forward dynamics (built from the residual alone) agrees
    generic = super(Gait, model).forward_dynamics(np.zeros(K), q, qd, tau, model.parameters)
    np.testing.assert_allclose(generic, model.accelerations(q, qd, tau), rtol=1e-10, atol=1e-9)


def test_upright_posture_is_an_equilibrium(model):
    q, zero = np.zeros((5, 1)), np.zeros((5, 1))
    np.testing.assert_allclose(model.bias_forces(q, zero), 0, atol=1e-12)
    np.testing.assert_allclose(model.stance_ground_force(q, zero, zero)[:, 0], [0, 75.0 * 9.81])


def test_energy_conserved_without_torques(model, state):
    q0, qd0 = state[0][:, 0], 0.5 * state[1][:, 0]

    def rhs(t, x):
        q, qd = x[:5, None], x[5:, None]
        return np.concatenate([x[5:], model.accelerations(q, qd, np.zeros((5, 1)))[:, 0]])

    sol = solve_ivp(rhs, (0, 0.3), np.concatenate([q0, qd0]), rtol=1e-11, atol=1e-11)
    energy = model.total_energy(sol.y[:5], sol.y[5:])
    assert np.ptp(energy) < 1e-7 * abs(energy[0])


def test_sign_conventions_by_momentum(model, state):
    """All angles measured the same way: checks that break if one link were measured the other way."""
    q, qd, _, tau = state
    origin = (0.0, 0.0)
    # (1) rotating every link together is a rotation about the stance foot: H_O = 1^T M qd
    H = model.angular_momentum_about(origin, q, qd)
    Mqd = np.einsum("jkn,kn->jn", np.array(model.mass_matrix(q)), qd)
    np.testing.assert_allclose(H, Mqd.sum(axis=0), rtol=1e-12)
    # (2) the same momentum computed independently from the stick figure's link velocities
    _, H_links = momentum_from_links(model, origin, q, qd)
    np.testing.assert_allclose(H_links, H, rtol=1e-12)
    # (3) dH_O/dt = moment of gravity about O + ankle torque on the leg (-tau_1); knee and hip torques
    #     are internal. dH/dt by complex step along the trajectory direction (qd, qdd).
    qdd = model.accelerations(q, qd, tau)
    h = 1e-30
    dHdt = np.imag(model.angular_momentum_about(origin, q + 1j * h * qd, qd + 1j * h * qdd)) / h
    masses = [4.575, 7.5, 50.85, 7.5, 4.575]
    gravity_moment = sum(-m * 9.81 * c[0] for m, c in zip(masses, com_positions_from_joints(model, q)))
    np.testing.assert_allclose(dHdt, gravity_moment - tau[0], rtol=1e-9)

    # (4) linear momentum: ground force = dP/dt + m g, P from the link velocities along
    #     q(s) = q + s qd + s^2 / 2 qdd (complex step), dP/dt by central differences in s
    def momentum(s):
        return momentum_from_links(model, origin, q + s * qd + 0.5 * s**2 * qdd, qd + s * qdd)[0]

    ds = 1e-6
    dPdt = (momentum(ds) - momentum(-ds)) / (2 * ds)
    np.testing.assert_allclose(
        model.stance_ground_force(q, qd, qdd), dPdt + np.array([[0.0], [75.0 * 9.81]]), rtol=1e-7, atol=1e-6
    )


def test_joint_angle_meaning(model):
    """Knee and hip flexion positive when bent forward as a person walking in +x would."""
    q = np.array([[0.0], [0.3], [0.0], [0.4], [0.1]])
    P = model.joint_positions(q)
    phi = model.joint_angles(q)[:, 0]
    assert P["swing_knee"][0, 0] > P["hip"][0, 0] and phi[3] == pytest.approx(0.4)  # swing hip flexed
    assert phi[4] == pytest.approx(0.3)  # swing shank behind the thigh line
    assert P["hip"][0, 0] < P["stance_knee"][0, 0] and phi[1] == pytest.approx(0.3)  # stance knee bent
    lean = np.array([[-0.2], [-0.2], [0.0], [0.0], [0.0]])
    assert model.joint_angles(lean)[0, 0] == pytest.approx(0.2)
    assert model.joint_positions(lean)["hip"][0, 0] > 0  # stance leg leaning forward


def test_relabelling_is_an_involution_and_swaps_the_legs(model, state):
    q = state[0]
    np.testing.assert_array_equal(model.relabel(model.relabel(q)), q)
    # the relabelled configuration is the same body seen from the other foot
    before, after = model.joint_positions(q), model.joint_positions(model.relabel(q))
    shift = model.swing_foot_position(q)
    for old, new in [
        ("stance_foot", "swing_foot"),
        ("stance_knee", "swing_knee"),
        ("hip", "hip"),
        ("trunk_top", "trunk_top"),
    ]:
        np.testing.assert_allclose(after[new] + shift, before[old], atol=1e-14)
        np.testing.assert_allclose(after[old] + shift, before[new], atol=1e-14)


def test_heel_strike(model):
    q = step_configuration(model)
    assert abs(model.swing_foot_position(q)[1, 0]) < 1e-12 and model.swing_foot_position(q)[0, 0] > 0.4
    qd_minus = np.array([[-1.6], [-1.2], [0.1], [-1.0], [-1.8]])
    assert model.swing_foot_velocity(q, qd_minus)[1, 0] < 0  # arriving downward
    qd_plus_old, trailing_velocity, impulse = model.impact_velocities(q, qd_minus)
    q_plus, qd_plus, impulse2 = model.heel_strike(q, qd_minus)
    np.testing.assert_array_equal(impulse, impulse2)
    impact_point = model.swing_foot_position(q)[:, 0]
    # new stance foot at rest after impact (floating model: trailing foot velocity + chain velocity)
    np.testing.assert_allclose(trailing_velocity + model.swing_foot_velocity(q, qd_plus_old), 0, atol=1e-12)
    # whole-body angular momentum about the impact point is conserved (independent computation)
    P_minus, H_minus = momentum_from_links(model, impact_point, q, qd_minus)
    P_plus, H_plus = momentum_from_links(model, impact_point, q, qd_plus_old, trailing_velocity[:, 0])
    np.testing.assert_allclose(H_plus, H_minus, rtol=1e-10)
    # ... and equals the momentum of the relabelled pinned model about its stance foot
    np.testing.assert_allclose(model.angular_momentum_about((0.0, 0.0), q_plus, qd_plus), H_minus, rtol=1e-10)
    # linear momentum changes by the impulse
    np.testing.assert_allclose(P_plus - P_minus, impulse, rtol=1e-10, atol=1e-10)
    # the new swing foot (the trailing foot) moves with the floating model's foot velocity
    np.testing.assert_allclose(model.swing_foot_velocity(q_plus, qd_plus), trailing_velocity, atol=1e-12)
    assert impulse[1, 0] > 0  # ground pushes up
    np.testing.assert_array_equal(q_plus, model.relabel(q))


def test_residual_numpy_matches_casadi(model, state):
    q, qd, qdd, tau = state
    syms = [ca.SX.sym(name, 5, K) for name in ("q", "qd", "qdd", "u")]
    m_trunk = ca.SX.sym("m_trunk")  # a design variable enters symbolically
    p_sym = dict(model.parameters, m_trunk=m_trunk)
    r = model.residual(np.zeros(K), *syms, p_sym)
    f = ca.Function("r", syms + [m_trunk], [r])
    p_num = dict(model.parameters, m_trunk=48.0)
    expected = model.residual(np.zeros(K), q, qd, qdd, tau, p_num)
    np.testing.assert_allclose(np.array(f(q, qd, qdd, tau, 48.0)), expected, rtol=1e-12, atol=1e-9)
    # the heel-strike map and the swing foot run symbolically too
    hs = ca.Function("hs", syms[:2], list(model.heel_strike(syms[0], syms[1])))
    for numeric, symbolic in zip(model.heel_strike(q, qd), hs(q, qd)):
        np.testing.assert_allclose(np.array(symbolic), numeric, rtol=1e-10, atol=1e-10)


def test_complex_step_derivatives(model, state):
    q, qd, qdd, tau = state
    t, h = np.zeros(K), 1e-30
    direction = np.random.default_rng(1).normal(size=(5, K))
    cs = np.imag(model.residual(t, q + 1j * h * direction, qd, qdd, tau, model.parameters)) / h
    qs = ca.SX.sym("q", 5, K)
    r = model.residual(t, qs, qd, qdd, tau, model.parameters)
    jac = ca.Function("J", [qs], [ca.jacobian(ca.vec(r), ca.vec(qs))])
    exact = (np.array(jac(q)) @ direction.ravel(order="F")).reshape((5, K), order="F")
    np.testing.assert_allclose(cs, exact, rtol=1e-10, atol=1e-8)
    # through the impact map (a linear solve) as well, against central differences
    step = 1e-6
    cs_hs = np.imag(model.heel_strike(q, qd + 1j * h * direction)[1]) / h
    fd_hs = (model.heel_strike(q, qd + step * direction)[1] - model.heel_strike(q, qd - step * direction)[1]) / (
        2 * step
    )
    np.testing.assert_allclose(cs_hs, fd_hs, rtol=1e-6, atol=1e-7)
