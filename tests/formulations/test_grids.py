"""Non-uniform grids: every formulation on node times t_0 = 0 < ... < t_N = T.

Observed orders on smoothly graded grids t = T s^p (s uniform) equal the uniform-grid orders; a
uniform array grid is the integer grid; the non-uniform stencils (CD's differences, Spline's B-spline
basis, Hermite's scaled basis) are exact where they must be; both backends and the nested
formulation's variable-step recursion and its sensitivities agree.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem, simulation_problem
from dynopt_lite.formulations import SIMULTANEOUS
from dynopt_lite.formulations.cd import difference_stencils
from dynopt_lite.formulations.sensitivity import design_gradients, integrate_newmark
from dynopt_lite.formulations.spline import basis_matrices, knot_vector
from dynopt_lite.models import oscillator_exact

GRADED = (101, 201, 401)
#: the uniform-grid order of the displacement at the nodes (tests/formulations/test_orders.py observes it)
UNIFORM_ORDER = {"tr": 2, "hs": 4, "cd": 2, "newmark": 2, "hermite": 4, "spline": 2}


def graded(nodes: int, horizon: float, power: float = 1.5) -> np.ndarray:
    """t = T s^p on uniform s: intervals growing smoothly from about T (1/N)^p to p T / N."""
    return horizon * np.linspace(0.0, 1.0, nodes) ** power


def _errors(formulation, grids):
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for t in grids:
        solution = dl.simulate_formulation(problem, formulation, t)
        assert solution.success, solution.message
        assert np.array_equal(solution.t, t)
        exact, _, _ = oscillator_exact(solution.t, q0, v0, **problem.model.parameters)
        errors.append(np.max(np.abs(solution.q[0] - exact)))
    return np.array(errors)


@pytest.mark.parametrize("formulation", SIMULTANEOUS)
def test_observed_order_on_graded_grids_equals_the_uniform_order(formulation):
    horizon = simulation_problem().horizon
    errors = _errors(formulation, [graded(k, horizon) for k in GRADED])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders - UNIFORM_ORDER[formulation]) < 0.3), (orders, errors)


@pytest.mark.parametrize("formulation", SIMULTANEOUS)
def test_a_uniform_array_grid_is_the_integer_grid(formulation):
    problem = simulation_problem()
    by_count = dl.simulate_formulation(problem, formulation, 41)
    by_times = dl.simulate_formulation(problem, formulation, np.linspace(0.0, problem.horizon, 41))
    for a, b in ((by_count.q, by_times.q), (by_count.qd, by_times.qd), (by_count.qdd, by_times.qdd)):
        assert np.max(np.abs(a - b)) <= 1e-14


def test_cd_differences_are_exact_for_quadratics_and_second_order_for_velocities():
    t = np.sort(np.random.default_rng(0).uniform(0.0, 1.0, 9))
    t = np.concatenate([[0.0], t, [1.0]])
    h = np.diff(t)
    extended = np.concatenate([[t[0] - h[0]], t, [t[-1] + h[-1]]])
    D1, D2 = difference_stencils(h)
    q = 3.0 - 2.0 * extended + 5.0 * extended**2
    assert np.allclose(q @ D1, -2.0 + 10.0 * t, atol=1e-10)
    assert np.allclose(q @ D2, 10.0, atol=1e-9)


def test_spline_basis_on_non_uniform_knots_matches_scipy_bspline():
    t = graded(9, 2.0, 2.0)
    knots = knot_vector(t)
    N = t.size - 1
    for d, B in enumerate(basis_matrices(t)):
        assert B.shape == (N + 3, N + 1)
        assert np.all((np.abs(B.toarray()) > 1e-13).sum(axis=0) <= 3)  # three B-splines at every knot
        for i in range(N + 3):
            coefficients = np.zeros(N + 3)
            coefficients[i] = 1.0
            values = BSpline(knots, coefficients, 3).derivative(d)(t) if d else BSpline(knots, coefficients, 3)(t)
            assert np.allclose(B.toarray()[i], values, atol=1e-10), (d, i)


def test_spline_is_newmark_linear_acceleration_on_a_non_uniform_grid():
    problem = simulation_problem()
    t = graded(61, problem.horizon, 1.7)
    spline = dl.simulate_formulation(problem, "spline", t)
    newmark = dl.simulate_formulation(problem, "newmark", t, beta=1.0 / 6.0, gamma=0.5)
    assert np.max(np.abs(spline.q - newmark.q)) < 1e-12
    assert np.max(np.abs(spline.qd - newmark.qd)) < 1e-11


def test_tr_equals_newmark_average_acceleration_on_a_non_uniform_grid():
    problem = simulation_problem()
    t = graded(61, problem.horizon, 1.7)
    tr = dl.simulate_formulation(problem, "tr", t)
    newmark = dl.simulate_formulation(problem, "newmark", t)
    assert np.max(np.abs(tr.q - newmark.q)) < 1e-13


def test_nested_newmark_recursion_is_second_order_on_graded_grids():
    problem = simulation_problem()
    q0, v0 = problem.initial_state
    errors = []
    for nodes in GRADED:
        t = graded(nodes, problem.horizon)
        response = integrate_newmark(problem.model, t, q0, v0, None, problem.model.parameters)
        exact, _, _ = oscillator_exact(t, q0[0], v0[0], **problem.model.parameters)
        errors.append(np.max(np.abs(response.q[0] - exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2) < 0.3), orders


def test_nested_formulation_is_newmark_on_the_same_grid():
    problem = simulation_problem()
    t = graded(41, problem.horizon)
    newmark = dl.simulate_formulation(problem, "newmark", t)
    q0, v0 = problem.initial_state
    response = integrate_newmark(problem.model, t, q0, v0, None, problem.model.parameters)
    assert np.max(np.abs(response.q - newmark.q)) < 1e-12


@pytest.mark.parametrize("method", ["direct", "adjoint"])
def test_nested_sensitivities_on_a_non_uniform_grid_match_central_differences(method):
    problem = isolator_problem()
    t = graded(31, problem.horizon, 1.8)
    exact = design_gradients(problem, nodes=t, method=method)
    fd = design_gradients(problem, nodes=t, method="fd")
    assert np.allclose(exact.cost_gradient, fd.cost_gradient, rtol=1e-5, atol=1e-7)
    assert np.allclose(exact.constraint_jacobian, fd.constraint_jacobian, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("formulation", SIMULTANEOUS)
def test_both_backends_evaluate_the_same_nlp_on_a_non_uniform_grid(formulation):
    import casadi as ca

    problem = isolator_problem()
    transcription = dl.transcribe(problem, formulation, graded(23, problem.horizon, 1.4))
    z = np.random.default_rng(1).uniform(0.2, 1.0, transcription.layout.size)
    cost_terms, g = transcription.evaluate(z)
    symbol = ca.SX.sym("z", transcription.layout.size)
    symbolic = ca.Function(
        "nlp", [symbol], [ca.sum1(transcription.evaluate(symbol)[0]), transcription.evaluate(symbol)[1]]
    )
    cost_symbolic, g_symbolic = symbolic(z)
    assert np.isclose(float(cost_symbolic), np.sum(cost_terms), rtol=1e-13)
    assert np.allclose(g_symbolic.full().ravel(), g, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("formulation", ["tr", "hs", "cd", "hermite", "spline", "conventional"])
def test_both_backends_reach_the_optimum_on_a_non_uniform_grid(formulation):
    problem = isolator_problem()
    t = graded(31, problem.horizon, 1.4)
    a = dl.solve(problem, formulation, t, "casadi")
    b = dl.solve(problem, formulation, t, "scipy")
    assert a.success and b.success, (a.message, b.message)
    assert np.array_equal(a.t, t) and np.array_equal(b.t, t)
    # trust-constr and SLSQP stop at their own tolerances (about 1e-4 relative on a uniform grid of
    # this size too)
    assert abs(a.cost - b.cost) <= 3e-3 * abs(a.cost)


def test_conventional_reaches_the_newmark_optimum_on_a_non_uniform_grid():
    problem = isolator_problem()
    t = graded(31, problem.horizon, 1.4)
    nested = dl.solve(problem, "conventional", t, "casadi")
    simultaneous = dl.solve(problem, "newmark", t, "casadi")
    assert nested.success and simultaneous.success
    assert abs(nested.cost - simultaneous.cost) <= 1e-6 * abs(simultaneous.cost)


@pytest.mark.parametrize("formulation", ["tr", "hs", "hermite"])
def test_error_estimate_tracks_the_true_error_on_graded_grids(formulation):
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    estimated, true = [], []
    for nodes in (41, 81, 161):
        solution = dl.simulate_formulation(problem, formulation, graded(nodes, problem.horizon))
        estimate = solution.error_estimate()
        assert np.allclose(estimate.intervals[:, 1] - estimate.intervals[:, 0], np.diff(solution.t))
        q, qd, _ = oscillator_exact(solution.t, q0, v0, **problem.model.parameters)
        error = np.vstack([solution.q - q, solution.qd - qd])
        true.append(float((np.abs(error) / estimate.state_scale[:, None]).max()))
        estimated.append(estimate.max())
    ratio = np.array(estimated) / np.array(true)
    assert np.all((ratio > 0.1) & (ratio < 10)), ratio
    orders = np.log2(np.array(estimated[:-1]) / np.array(estimated[1:]))
    assert np.all(np.abs(orders - UNIFORM_ORDER[formulation]) < 0.5), orders


def test_a_stored_solution_on_a_non_uniform_grid_rebuilds_its_interpolant():
    problem = isolator_problem()
    t = graded(21, problem.horizon, 1.4)
    solution = dl.solve(problem, "hermite", t, "casadi")
    rebuilt = type(solution).__mro__[0]  # the Solution class
    assert rebuilt is not None
    from dynopt_lite.formulations import formulation_entry

    interpolant = formulation_entry("hermite").stored_interpolant(solution, problem)
    times = np.linspace(0.0, problem.horizon, 57)
    for a, b in zip(interpolant(times), solution.interpolant(times)):
        if a is not None:
            assert np.allclose(a, b, atol=1e-12)


def test_compare_solves_on_the_non_uniform_grid_it_is_given():
    """``compare`` and ``solve_row`` pass an array of times through to the solve (not a uniform grid
    of as many points); the row counts its points."""
    from dynopt_lite.compare import compare
    from dynopt_lite.examples.oscillator import isolator_problem

    problem = isolator_problem()
    times = problem.horizon * np.linspace(0.0, 1.0, 31) ** 1.5
    comparison = compare(problem, nodes=times, formulations=("tr", "hs"), backends="casadi")
    for row, solution in zip(comparison, comparison.solutions):
        assert row["success"] and row["nodes"] == 31
        np.testing.assert_allclose(solution.t, times, rtol=0, atol=1e-12 * problem.horizon)
