"""Hermite (Section 6.3) and Spline (Section 6.4): observed orders against the oscillator's closed form,
the isolator design across backends and formulations, basis identities, and evaluation of the defects
on CasADi symbols and complex numbers (the two paths share one source)."""

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import BSpline

import dynopt_lite
from dynopt_lite import xp
from dynopt_lite.examples import oscillator as examples
from dynopt_lite.formulations.hermite import GAUSS_POINTS, Hermite
from dynopt_lite.formulations.spline import Spline, basis_matrices
from dynopt_lite.models import Oscillator, oscillator_exact
from dynopt_lite.problem import DesignVariable, Problem

GRIDS = (51, 101, 201, 401)
# Measured (T = 10 s, q0 = 0.1 m, v0 = -0.2 m/s): hermite 3.95 (26->51), 4.03, 4.01, 4.00, 4.00 (->801);
# spline 1.81 (26->51), 1.95, 1.98, 2.00, 2.00 (->801).
EXPECTED_ORDER = {"hermite": 4.0, "spline": 2.0}


def nodal_errors(formulation):
    problem = examples.simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for nodes in GRIDS:
        solution = dynopt_lite.simulate_formulation(problem, formulation, nodes, tolerance=1e-11)
        assert solution.success, solution.message
        exact, _, _ = oscillator_exact(solution.t, q0, v0, **problem.model.parameters)
        errors.append(np.max(np.abs(solution.q[0] - exact)))
    return np.array(errors)


@pytest.mark.parametrize("formulation", ["hermite", "spline"])
def test_observed_order_of_nodal_displacement(formulation):
    errors = nodal_errors(formulation)
    orders = np.log2(errors[:-1] / errors[1:])  # grids halve h
    expected = EXPECTED_ORDER[formulation]
    assert np.all(np.abs(orders - expected) < 0.3), (formulation, errors, orders)


def test_hermite_is_far_more_accurate_than_second_order_formulations():
    problem = examples.simulation_problem()
    exact, _, _ = oscillator_exact(np.linspace(0, problem.horizon, 101), 0.1, -0.2, **problem.model.parameters)
    error = {
        f: np.max(np.abs(dynopt_lite.simulate_formulation(problem, f, 101).q[0] - exact))
        for f in ("hermite", "spline", "cd")
    }
    assert error["hermite"] < 1e-3 * error["cd"]
    assert error["spline"] < error["cd"]  # measured 3.8e-3 vs 4.3e-3 m


def test_hermite_interpolant_satisfies_the_equations_at_the_gauss_points():
    problem = examples.simulation_problem()
    solution = dynopt_lite.simulate_formulation(problem, "hermite", 21)
    h = solution.t[1] - solution.t[0]
    t_c = (solution.t[:-1, None] + h * GAUSS_POINTS[None, :]).ravel()
    q, qd, qdd, u = solution(t_c)
    residual = problem.model.residual(t_c, q, qd, qdd, u, problem.model.parameters)
    assert np.max(np.abs(residual)) < 1e-9
    # at the nodes the interpolant matches the variables; node qdd is the forward dynamics
    q_n, qd_n, _, _ = solution(solution.t)
    assert np.allclose(q_n, solution.q, atol=1e-14) and np.allclose(qd_n, solution.qd, atol=1e-14)
    assert (
        np.max(
            np.abs(
                problem.model.residual(
                    solution.t, solution.q, solution.qd, solution.qdd, None, problem.model.parameters
                )
            )
        )
        < 1e-12
    )


def test_spline_basis_matrices_match_scipy_bspline():
    N, h = 7, 0.3
    knots = h * np.arange(-3, N + 4)
    t = h * np.arange(N + 1)
    for d, B in enumerate(basis_matrices(t)):
        for i in range(N + 3):
            coefficients = np.zeros(N + 3)
            coefficients[i] = 1.0
            values = BSpline(knots, coefficients, 3).derivative(d)(t) if d else BSpline(knots, coefficients, 3)(t)
            assert np.allclose(B.toarray()[i], values, atol=1e-12), (d, i)


def test_spline_trajectory_fit_and_interpolant_reproduce_the_nodes():
    problem = examples.simulation_problem()
    spline = Spline(problem, 41)
    exact = lambda t: (*(np.atleast_2d(v) for v in oscillator_exact(t, 0.1, -0.2, **problem.model.parameters)), None)
    c = spline.trajectory_variables(exact)["c"]
    z = spline.layout.pack({"c": c})
    q, qd, _, _ = spline.node_values(z, problem.model.parameters)
    q_exact, qd_exact, _, _ = exact(spline.t)
    assert np.allclose(q, q_exact, atol=1e-13)
    assert np.allclose(qd[:, [0, -1]], qd_exact[:, [0, -1]], atol=1e-12)
    q_i, qd_i, qdd_i, _ = spline.interpolant(z)(spline.t)
    q_n, qd_n, qdd_n, _ = spline.node_values(z, problem.model.parameters)
    assert np.allclose(q_i, q_n) and np.allclose(qd_i, qd_n) and np.allclose(qdd_i, qdd_n)


# -- the isolator design: hermite and spline on both backends, against tr and cd ------------------
@pytest.fixture(scope="module")
def isolator_solutions(tr_optimum):
    """{(formulation, backend): Solution} at 101 nodes; TR on CasADi is the shared ``tr_optimum``."""
    problem = examples.isolator_problem()
    solved = {
        (f, b): dynopt_lite.solve(problem, f, nodes=101, backend=b)
        for f in ("hermite", "spline", "cd")
        for b in ("casadi", "scipy")
        if b == "casadi" or f in ("hermite", "spline")
    }
    return {**solved, ("tr", "casadi"): tr_optimum}


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["hermite", "spline"])
def test_isolator_backends_agree(isolator_solutions, formulation):
    ipopt, scipy_ = isolator_solutions[(formulation, "casadi")], isolator_solutions[(formulation, "scipy")]
    assert ipopt.success and scipy_.success, (ipopt.summary(), scipy_.summary())
    assert abs(ipopt.cost - scipy_.cost) < 2e-3 * ipopt.cost
    for name in ("k", "c"):
        assert abs(ipopt.design[name] - scipy_.design[name]) < 1e-2 * ipopt.design[name]


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["hermite", "spline"])
def test_isolator_agrees_with_tr_and_cd(isolator_solutions, formulation):
    solution = isolator_solutions[(formulation, "casadi")]
    tr = isolator_solutions[("tr", "casadi")]
    assert tr.design["k"] == pytest.approx(0.2636, abs=1e-3) and tr.cost == pytest.approx(0.2564, abs=1e-3)
    for other in ("tr", "cd"):
        reference = isolator_solutions[(other, "casadi")]
        assert abs(solution.cost - reference.cost) < 1e-2 * reference.cost
        for name in ("k", "c"):
            assert abs(solution.design[name] - reference.design[name]) < 2e-2 * reference.design[name]


@pytest.mark.slow
def test_hermite_isolator_is_converged_at_101_nodes(isolator_solutions):
    """Fourth order: the 101-node hermite optimum is within 0.1 % of tr at 401 nodes (measured 0.05 %),
    and the re-simulated peak force is within 0.1 % of the grid cost (measured 0.06 %)."""
    hermite = isolator_solutions[("hermite", "casadi")]
    fine_tr = dynopt_lite.solve(examples.isolator_problem(), "tr", nodes=401, backend="casadi")
    assert fine_tr.success
    assert abs(hermite.cost - fine_tr.cost) < 1e-3 * fine_tr.cost
    assert abs(hermite.verify().peak - hermite.cost) < 1e-3 * hermite.cost


# -- one source for both paths: defects on CasADi symbols and on complex numbers -----------------
def actuated_problem():
    return Problem(
        Oscillator(actuated=True), 2.0, initial_state=([0.1], [0.0]), design=[DesignVariable("k", 0.1, 10.0, 4.0)]
    )


@pytest.mark.parametrize("cls", [Hermite, Spline])
def test_defects_on_casadi_symbols_and_complex_numbers(cls):
    transcription = cls(actuated_problem(), 6)
    size = transcription.layout.size
    rng = np.random.default_rng(3)
    z0 = rng.standard_normal(size)

    def defects(z):
        return xp.concat([vec for _, vec, _ in transcription.defects(z, transcription.design_values(z))])

    z_sym = ca.SX.sym("z", size)
    g_sym = defects(z_sym)
    assert isinstance(g_sym, ca.SX)
    g_fn = ca.Function("g", [z_sym], [g_sym, ca.jacobian(g_sym, z_sym)])
    g_casadi, jac_casadi = (np.array(v) for v in g_fn(z0))
    g_numpy = defects(z0)
    assert np.allclose(np.ravel(g_casadi), g_numpy, atol=1e-12)
    step = 1e-30
    jac_complex = np.column_stack([np.imag(defects(z0 + 1j * step * e)) / step for e in np.eye(size)])
    assert np.allclose(jac_complex, jac_casadi, atol=1e-10)
    assert np.count_nonzero(jac_casadi) < 0.5 * jac_casadi.size  # banded, not dense


def test_layouts_are_square_in_simulation_mode():
    problem = examples.simulation_problem()
    for cls, unknowns in ((Hermite, lambda N, n: 2 * n * (N + 1)), (Spline, lambda N, n: n * (N + 3))):
        transcription = cls(problem, 11)
        defects = sum(
            np.size(vec) for _, vec, _ in transcription.defects(transcription.layout.pack({}), problem.model.parameters)
        )
        assert defects + 2 * transcription.n == unknowns(transcription.N, transcription.n)
        assert transcription.layout.blocks["design"].size + defects + 2 == transcription.layout.size


def test_spline_is_newmark_linear_acceleration():
    """Spline collocation at the nodes reproduces Newmark beta = 1/6, gamma = 1/2 to round-off."""
    problem = examples.simulation_problem()
    solution = dynopt_lite.simulate_formulation(problem, "spline", 41)
    p = problem.model.parameters
    m, c, k = p["m"], p["c"], p["k"]
    t, h = solution.t, solution.t[1] - solution.t[0]
    force = p["F0"] * np.sin(p["omega"] * t)
    q, v = [0.1], [-0.2]
    a = [(force[0] - c * v[0] - k * q[0]) / m]
    for j in range(t.size - 1):
        predicted_q, predicted_v = q[j] + h * v[j] + h**2 / 3 * a[j], v[j] + h / 2 * a[j]
        a.append((force[j + 1] - c * predicted_v - k * predicted_q) / (m + c * h / 2 + k * h**2 / 6))
        q.append(predicted_q + h**2 / 6 * a[-1])
        v.append(predicted_v + h / 2 * a[-1])
    assert np.allclose(solution.q[0], q, atol=1e-13)
    assert np.allclose(solution.qd[0], v, atol=1e-13)
    assert np.allclose(solution.qdd[0], a, atol=1e-12)


@pytest.mark.parametrize("formulation, stable, unstable", [("hermite", 2.5, 8.0), ("spline", 2.5, 8.0)])
def test_conditional_stability(formulation, stable, unstable):
    """Undamped free vibration (omega = 2 rad/s): bounded for omega h below the documented limit
    (hermite 3, spline 2 sqrt(3)), growing without bound above it."""
    problem = Problem(Oscillator(damping=0.0, force_amplitude=0.0), 40.0, initial_state=([1.0], [0.0]))
    omega = 2.0
    for omega_h, bounded in ((stable, True), (unstable, False)):
        nodes = int(round(40.0 * omega / omega_h)) + 1
        peak = np.max(np.abs(dynopt_lite.simulate_formulation(problem, formulation, nodes).q))
        assert (peak < 1.05) if bounded else (peak > 100.0), (formulation, omega_h, peak)


def test_spline_equals_the_newmark_formulation_on_a_multi_dof_model():
    from dynopt_lite.models.suspension import Suspension

    model = Suspension()
    problem = Problem(model, 2.0, initial_state=(np.zeros(model.n), np.zeros(model.n)))
    spline = dynopt_lite.simulate_formulation(problem, "spline", 101)
    newmark = dynopt_lite.simulate_formulation(problem, "newmark", 101, beta=1 / 6, gamma=0.5)
    assert spline.success and newmark.success
    for a, b in ((spline.q, newmark.q), (spline.qd, newmark.qd), (spline.qdd, newmark.qdd)):
        assert np.max(np.abs(a - b)) < 1e-10 * max(1.0, np.max(np.abs(b)))
