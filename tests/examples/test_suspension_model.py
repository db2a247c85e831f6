"""The 5-DOF suspension model: matrices, residual on every backend, road, statics, starting design."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynopt_lite.datafiles import load_data
from dynopt_lite.models.suspension import DESIGN_VARIABLES, Suspension

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def model():
    return Suspension()


@pytest.fixture(scope="module")
def damped_tyres(model):
    """Nonzero tyre damping, so that the c4, c5 terms are exercised too."""
    return model.with_parameters(c4=300.0, c5=450.0)


def bump_start(model):
    return model.parameters["x0"] / model.parameters["v"]


def sample(K=7):
    t = np.linspace(0.0, 0.6, K)  # before, on and after the bump for both wheels
    return t, RNG.normal(size=(5, K)) * 0.01, RNG.normal(size=(5, K)) * 0.1, RNG.normal(size=(5, K))


def test_data_file_is_a_documented_substitute():
    data = load_data("suspension_5dof")
    assert "substitute" in data["note"] and "Haug & Arora 1979" in data["note"]
    assert tuple(data["design_variables"]["names"]) == DESIGN_VARIABLES
    for entry in data["parameters"].values():
        assert {"value", "unit", "provenance"} <= set(entry)
    assert set(data["constraint_groups"]["pointwise"]) == {
        "seat_travel",
        "front_stroke",
        "rear_stroke",
        "front_tyre",
        "rear_tyre",
        "peak_acceleration",
    }


def test_starting_design_is_the_default(model):
    expected = dict(k1=2e4, c1=1e3, k2=3e4, c2=2e3, k3=3e4, c3=2e3)
    assert {k: model.parameters[k] for k in DESIGN_VARIABLES} == expected
    assert model.coordinate_names == ("z1", "z2", "theta", "z4", "z5")


def test_matrices_are_symmetric_with_the_same_pattern(damped_tyres):
    K, C = damped_tyres.stiffness_matrix(), damped_tyres.damping_matrix()
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-14 * np.abs(K).max())
    np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-14 * np.abs(C).max())
    np.testing.assert_array_equal(K != 0, C != 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)  # every mode is restrained by a spring


def test_stiffness_is_the_hessian_of_the_potential_energy(model):
    t = np.array([0.17])  # on the bump: the road shift does not change the Hessian
    q0 = RNG.normal(size=(5, 1)) * 0.01
    step = 1e-3
    E = np.eye(5) * step

    def V(q):
        return model.potential_energy(t, q)[0]

    H = np.array(
        [
            [
                (
                    V(q0 + E[:, [i]] + E[:, [j]])
                    - V(q0 + E[:, [i]] - E[:, [j]])
                    - V(q0 - E[:, [i]] + E[:, [j]])
                    + V(q0 - E[:, [i]] - E[:, [j]])
                )
                / (4 * step**2)
                for j in range(5)
            ]
            for i in range(5)
        ]
    )
    K = model.stiffness_matrix()
    np.testing.assert_allclose(H, K, rtol=1e-6, atol=1e-6 * np.abs(K).max())


def test_residual_is_M_qdd_plus_C_qd_plus_K_q_minus_road_force(damped_tyres):
    m = damped_tyres
    p = m.parameters
    t, q, qd, qdd = sample()
    M, C, K = m.mass_matrix(), m.damping_matrix(), m.stiffness_matrix()
    F = M @ qdd + C @ qd + K @ q - m.residual(t, q, qd, qdd, None, p)
    y_f, y_r, dy_f, dy_r = m.road_inputs(t)
    assert np.any(y_f > 0) and np.any(y_r > 0)
    scale = p["k4"] * p["h"]
    np.testing.assert_allclose(F[:3], 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(F[3], p["k4"] * y_f + p["c4"] * dy_f, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(F[4], p["k5"] * y_r + p["c5"] * dy_r, rtol=1e-10, atol=1e-12 * scale)


def test_forward_dynamics_solves_the_residual(damped_tyres):
    t, q, qd, _ = sample()
    qdd = damped_tyres.forward_dynamics(t, q, qd, None, damped_tyres.parameters)
    R = damped_tyres.residual(t, q, qd, qdd, None, damped_tyres.parameters)
    np.testing.assert_allclose(R, 0.0, atol=1e-9)


def test_complex_step_gives_the_stiffness_columns(model):
    t, q, qd, qdd = sample(3)
    step = 1e-30
    K = model.stiffness_matrix()
    for j in range(5):
        dq = np.zeros((5, 3))
        dq[j] = step
        R = model.residual(t, q + 1j * dq, qd, qdd, None, model.parameters)
        np.testing.assert_allclose(R.imag / step, np.repeat(K[:, [j]], 3, axis=1), rtol=1e-12)


def test_complex_step_in_a_design_variable(model):
    t, q, qd, qdd = sample(3)
    step = 1e-30
    p = dict(model.parameters, k2=model.parameters["k2"] + 1j * step)
    dR = model.residual(t, q, qd, qdd, None, p).imag / step
    delta2 = model.relative_displacements(t, q)[1]
    D = model.relative_displacement_matrix()
    np.testing.assert_allclose(dR, np.outer(D[1], delta2), rtol=1e-12, atol=1e-15)


def test_casadi_symbols_match_numpy(damped_tyres):
    m = damped_tyres
    t, q, qd, qdd = sample()
    Q, Qd, Qdd = (ca.SX.sym(name, 5, t.size) for name in ("q", "qd", "qdd"))
    design = ca.SX.sym("design", len(DESIGN_VARIABLES))
    p = dict(m.parameters, **{k: design[i] for i, k in enumerate(DESIGN_VARIABLES)})
    outputs = [m.residual(t, Q, Qd, Qdd, None, p), m.relative_displacements(t, Q, p), ca.vertcat(*m.static_sag(p))]
    f = ca.Function("suspension", [Q, Qd, Qdd, design], outputs)
    values = np.array([m.parameters[k] for k in DESIGN_VARIABLES]) * 1.3
    numeric = dict(m.parameters, **dict(zip(DESIGN_VARIABLES, values)))
    R, delta, sag = (np.array(out) for out in f(q, qd, qdd, values))
    np.testing.assert_allclose(R, m.residual(t, q, qd, qdd, None, numeric), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(delta, m.relative_displacements(t, q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sag.ravel(), m.static_sag(numeric), rtol=1e-12)


def test_symbolic_road_parameters(model):
    t = np.linspace(0.0, 0.6, 13)
    h = ca.SX.sym("h")
    y = ca.Function("road", [h], [ca.vertcat(*model.road_inputs(t, dict(model.parameters, h=h)))])
    expected = np.array(model.road_inputs(t, dict(model.parameters, h=0.08)))
    np.testing.assert_allclose(np.array(y(0.08)), expected, atol=1e-15)


def test_rear_wheel_meets_the_bump_L_over_v_later(model):
    p = model.parameters
    lag = (p["a"] + p["b"]) / p["v"]
    t = np.linspace(0.0, 0.5, 101)
    y_f, _, dy_f, _ = model.road_inputs(t)
    _, y_r, _, dy_r = model.road_inputs(t + lag)
    np.testing.assert_allclose(y_r, y_f, atol=1e-15)
    np.testing.assert_allclose(dy_r, dy_f, atol=1e-12)
    assert y_f.max() == pytest.approx(p["h"])
    np.testing.assert_array_equal(y_f[t < bump_start(model)], 0.0)
    x = np.array([p["x0"] + p["Lb"] / 2])
    assert model.road_profile(x)[0] == pytest.approx(p["h"])


def test_static_equilibrium_before_the_bump(damped_tyres):
    t = np.linspace(0.0, bump_start(damped_tyres), 11)
    zero = np.zeros((5, t.size))
    R = damped_tyres.residual(t, zero, zero, zero, None, damped_tyres.parameters)
    np.testing.assert_array_equal(R, 0.0)


def test_static_loads_and_limits(model):
    p = model.parameters
    W_f, W_r = model.static_loads()
    assert W_f + W_r == pytest.approx(p["g"] * (p["m1"] + p["m2"]))
    front, rear = model.tyre_deflection_limits()
    assert front == pytest.approx((W_f + p["m4"] * p["g"]) / p["k4"])
    assert rear == pytest.approx((W_r + p["m5"] * p["g"]) / p["k5"])
    assert model.static_sag() == pytest.approx((p["m1"] * p["g"] / p["k1"], W_f / p["k2"], W_r / p["k3"]))


def simulate(model):
    """Tight-tolerance re-simulation: qdd = M^-1 (F - C qd - K q)."""
    p = model.parameters
    M_inv = np.linalg.inv(model.mass_matrix())
    C, K = model.damping_matrix(), model.stiffness_matrix()

    def rhs(t, x):
        q, qd = x[:5], x[5:]
        y_f, y_r, dy_f, dy_r = (r[0] for r in model.road_inputs(np.array([t])))
        F = np.array([0.0, 0.0, 0.0, p["k4"] * y_f + p["c4"] * dy_f, p["k5"] * y_r + p["c5"] * dy_r])
        return np.concatenate([qd, M_inv @ (F - C @ qd - K @ q)])

    T = load_data("suspension_5dof")["horizon"]["T"]["value"]
    sol = solve_ivp(rhs, (0.0, T), np.zeros(10), rtol=1e-9, atol=1e-12, max_step=1e-3)
    assert sol.success
    q, qd = sol.y[:5], sol.y[5:]
    qdd = model.forward_dynamics(sol.t, q, qd, None, p)
    return sol.t, q, qdd


def test_starting_design_is_infeasible(model):
    t, q, qdd = simulate(model)
    peaks = np.abs(model.relative_displacements(t, q)).max(axis=1)
    limits = load_data("suspension_5dof")["limits"]
    front_tyre, rear_tyre = model.tyre_deflection_limits()
    assert peaks[0] > limits["seat_travel"]["value"]  # seat travel ~0.0147 m > 0.01 m
    assert peaks[4] > rear_tyre  # rear tyre ~0.0200 m > 0.0150 m
    assert peaks[1] < limits["suspension_stroke"]["value"] and peaks[2] < limits["suspension_stroke"]["value"]
    assert peaks[3] < front_tyre
    assert np.abs(qdd[0]).max() == pytest.approx(5.415, rel=1e-3)  # peak |zdd1| in m/s^2
    assert all(s <= limit for s, limit in zip(model.static_sag(), (0.05, 0.12, 0.12)))


@pytest.mark.parametrize(
    "name, value",
    [("m1", 0.0), ("I", -1.0), ("a", 0.0), ("b", -1.47), ("k4", 0.0), ("k5", -2e5), ("Lb", 0.0), ("c2", -1.0)],
)
def test_bad_parameters_raise(model, name, value):
    with pytest.raises(ValueError, match=f"parameter {name} "):
        model.with_parameters(**{name: value})


def test_bad_data_file_raises():
    data = load_data("suspension_5dof")
    data["parameters"]["m4"] = dict(data["parameters"]["m4"], value=0.0)
    with pytest.raises(ValueError, match="parameter m4"):
        Suspension(data)
    with pytest.raises(ValueError, match="unknown parameter"):
        Suspension().with_parameters(mass=1.0)
