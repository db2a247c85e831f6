"""Forces as design in the conventional (nested) formulation: the control grid, the force-parameter
sensitivities (direct and adjoint against central differences, the CasADi recursion against both), a
free initial state, and the nested optimum against the simultaneous Newmark formulation's on the same
discrete problem."""

import casadi as ca
import numpy as np
import pytest

import dynopt_lite
from dynopt_lite.examples.double_integrator import double_integrator_problem, optimal_cost
from dynopt_lite.examples.oscillator import transmitted_force
from dynopt_lite.formulations.control_grid import control_times, interpolation_matrix
from dynopt_lite.formulations.conventional import Conventional
from dynopt_lite.formulations.sensitivity import finite_differences
from dynopt_lite.models.oscillator import Oscillator
from dynopt_lite.problem import Cost, DesignVariable, PathConstraint, Problem

FORCE_LIMIT = 0.3  # N
EFFORT_WEIGHT = 0.05  # 1/(N s): makes the forces of the min-max optimum unique


def active_isolator_problem(horizon: float = 4.0) -> Problem:
    """The isolator (k, c for the least peak transmitted force, |q| <= 0.5 m) with a bounded actuator
    force u(t) as design too, and a small effort term."""
    return Problem(
        Oscillator(actuated=True),
        horizon,
        design=[DesignVariable("k", 0.1, 10.0, 2.0), DesignVariable("c", 0.05, 2.0, 0.5)],
        force_bounds=([-FORCE_LIMIT], [FORCE_LIMIT]),
        initial_state=([0.0], [0.0]),
        path_constraints=[PathConstraint("displacement", lambda r: r.q[0, :], -0.5, 0.5)],
        cost=Cost(
            peak=transmitted_force,
            integral=lambda r: EFFORT_WEIGHT * r.u[0, :] ** 2,
            peak_name="peak_force",
        ),
        name="active_isolator",
    )


def stacked_fd(conv, z):
    cost, g, df, dg = finite_differences(conv, z)
    return np.vstack([df, dg])


def stacked(conv, z, method):
    _, _, df, dg = conv.gradients(z, method)
    return np.vstack([df, dg])


def relative_error(J, reference):
    return np.linalg.norm(J - reference) / np.linalg.norm(reference)


def varied_start(conv, seed=0):
    """A start with varied control values (a non-trivial point for the derivative checks)."""
    rng = np.random.default_rng(seed)
    z = conv.start()
    block = conv.layout.blocks["controls"]
    z[block.slice] = np.clip(0.2 * rng.standard_normal(block.size), block.lower, block.upper)
    if "initial_state" in conv.layout.blocks:
        z[conv.layout.blocks["initial_state"].slice] = 0.1 * rng.standard_normal(2 * conv.n)
    return z


# -- the control grid -----------------------------------------------------------------------------
def test_control_grid_interpolates_piecewise_linearly():
    t = np.linspace(0.0, 2.0, 9)
    W = interpolation_matrix(t, control_times(t, None))
    np.testing.assert_array_equal(W, np.eye(9))  # default: the nodal values
    times = control_times(t, 3)
    W = interpolation_matrix(t, times)
    np.testing.assert_allclose(W.sum(axis=1), 1.0)
    values = 2.0 - 3.0 * times  # a linear function is reproduced exactly
    np.testing.assert_allclose(W @ values, 2.0 - 3.0 * t, atol=1e-14)


# -- the force-parameter sensitivities --------------------------------------------------------------
@pytest.mark.parametrize("control_points", [None, 7])
def test_direct_and_adjoint_match_central_differences_with_forces(control_points):
    conv = Conventional(active_isolator_problem(), 41, control_points=control_points)
    z = varied_start(conv)
    reference = stacked_fd(conv, z)
    direct, adjoint = stacked(conv, z, "direct"), stacked(conv, z, "adjoint")
    assert relative_error(direct, reference) <= 1e-6
    assert relative_error(adjoint, reference) <= 1e-6
    assert relative_error(adjoint, direct) <= 1e-12


def free_start_problem():
    """A nonlinear two-DOF model with a force and no given initial state (the initial state is a
    variable of the nested formulation): the coupled problem of the conventional tests."""
    from test_conventional import coupled_problem  # the same folder: on sys.path under pytest's default import mode

    return coupled_problem().replace(initial_state=None)


def test_sensitivities_of_a_free_initial_state_and_forces_match_central_differences():
    conv = Conventional(free_start_problem(), 31, control_points=11)
    assert list(conv.layout.blocks) == ["controls", "initial_state", "design", "peak"]
    z = varied_start(conv, seed=1)
    reference = stacked_fd(conv, z)
    direct, adjoint = stacked(conv, z, "direct"), stacked(conv, z, "adjoint")
    assert relative_error(direct, reference) <= 1e-6
    assert relative_error(adjoint, reference) <= 1e-6
    assert relative_error(adjoint, direct) <= 1e-11


@pytest.mark.parametrize("make_problem", [active_isolator_problem, free_start_problem])
def test_symbolic_recursion_derivatives_match_the_dsa(make_problem):
    """The CasADi path (the recursion in SX, differentiated by AD) against the SciPy path's DSA."""
    conv = Conventional(make_problem(), 31, control_points=9)
    assert conv.symbol_type is ca.MX  # control values: the steps as calls, not inlined
    z = varied_start(conv, seed=2)
    cost, constraints, cost_gradient, jacobian = conv.gradients(z, "direct")
    for symbol in (ca.SX, ca.MX):
        z_sym = symbol.sym("z", conv.nz)
        f_sym, g_sym = conv.symbolic(z_sym, conv.newton_steps())
        evaluate = ca.Function("fg", [z_sym], [f_sym, g_sym, ca.jacobian(ca.vertcat(f_sym, g_sym), z_sym)])
        f, g, J = (np.array(v) for v in evaluate(z))
        assert abs(f.item() - cost) <= 1e-9 * max(1.0, abs(cost)), symbol
        np.testing.assert_allclose(np.ravel(g), constraints, atol=1e-9)
        assert relative_error(J, np.vstack([cost_gradient, jacobian])) <= 1e-8, symbol


# -- the same discrete problem: nested against simultaneous Newmark ---------------------------------
@pytest.fixture(scope="module")
def newmark_isolator():
    solution = dynopt_lite.solve(active_isolator_problem(), "newmark", nodes=41, backend="casadi")
    assert solution.success, solution.message
    return solution


@pytest.mark.parametrize("backend, solver", [("casadi", "ipopt"), ("scipy", "slsqp")])
def test_nested_isolator_with_forces_equals_newmark(newmark_isolator, backend, solver):
    solution = dynopt_lite.solve(active_isolator_problem(), "conventional", nodes=41, backend=backend, solver=solver)
    assert solution.success, solution.message
    assert abs(solution.cost - newmark_isolator.cost) <= 1e-6 * max(1.0, newmark_isolator.cost)
    np.testing.assert_allclose(solution.design_vector, newmark_isolator.design_vector, rtol=1e-4)
    np.testing.assert_allclose(solution.u, newmark_isolator.u, atol=1e-3)
    assert np.any(np.abs(solution.u) > 0.5 * FORCE_LIMIT)  # the actuator does work


@pytest.mark.parametrize("backend, solver", [("casadi", "ipopt"), ("scipy", "slsqp")])
def test_nested_double_integrator_equals_newmark(backend, solver):
    """Rest to rest, x: 0 -> 1 m in 1 s, least integral of u^2: the same discrete optimum, and near
    J* = 12 / T^3."""
    problem = double_integrator_problem()
    newmark = dynopt_lite.solve(problem, "newmark", nodes=41, backend="casadi")
    nested = dynopt_lite.solve(problem, "conventional", nodes=41, backend=backend, solver=solver)
    assert newmark.success and nested.success, nested.message
    assert abs(nested.cost - newmark.cost) <= 1e-6 * newmark.cost
    np.testing.assert_allclose(nested.u, newmark.u, atol=1e-5)
    assert abs(nested.cost - optimal_cost()) <= 1e-2 * optimal_cost()


def test_a_coarser_control_grid_costs_at_least_as_much():
    """Control points at every other grid point: a subset of the nodal forces, so a cost no lower."""
    problem = double_integrator_problem()
    fine = dynopt_lite.solve(problem, "conventional", nodes=41, backend="casadi")
    coarse = dynopt_lite.solve(problem, "conventional", nodes=41, formulation_options={"control_points": 21})
    assert fine.success and coarse.success
    assert coarse.cost >= fine.cost - 1e-9
    assert coarse.stats["control_points"] == 21 and fine.stats["control_points"] == 41
    assert coarse.stats["n_variables"] == 21


def test_free_initial_state_is_found_by_the_nested_formulation():
    """The double integrator with x(0) free: the nested optimum equals Newmark's (same problem)."""
    problem = double_integrator_problem().replace(
        initial_state=None, final_state=([1.0], [0.0]), boundary_conditions=[]
    )
    from dynopt_lite import xp
    from dynopt_lite.problem import BoundaryCondition

    problem = problem.replace(
        boundary_conditions=[BoundaryCondition("start", lambda q0, v0, qT, vT, p: xp.concat([q0[0], v0[0]]), 2)]
    )
    newmark = dynopt_lite.solve(problem, "newmark", nodes=21, initial_guess="interpolation")
    nested = dynopt_lite.solve(problem, "conventional", nodes=21, initial_guess="interpolation")
    assert newmark.success and nested.success, nested.message
    assert abs(nested.cost - newmark.cost) <= 1e-6 * newmark.cost


# -- what the formulation refuses ---------------------------------------------------------------------
def test_an_overconstrained_nested_problem_is_refused_before_the_solve():
    """One design variable and two final conditions: more equality rows than variables."""
    problem = Problem(
        Oscillator(),
        2.0,
        design=[DesignVariable("k", 0.5, 10.0, 4.0)],
        initial_state=([0.1], [0.0]),
        final_state=([0.0], [0.0]),
        name="overconstrained",
    )
    with pytest.raises(ValueError, match=r"2 equality rows .*final_state \(2\).* only 1 variables"):
        dynopt_lite.solve(problem, "conventional", nodes=21)


def test_a_control_grid_of_fewer_than_two_points_is_refused():
    with pytest.raises(ValueError, match="control_points"):
        Conventional(double_integrator_problem(), 21, control_points=1)
    with pytest.raises(TypeError, match="control_points"):
        Conventional(double_integrator_problem(), 21, control_points=2.5)


# -- the human models: the conventional formulation applies and its row says what happened -----------
def test_the_conventional_formulation_applies_to_the_arm_and_the_gait():
    from dynopt_lite.examples.arm import lifting_problem
    from dynopt_lite.examples.gait import step_problem
    from dynopt_lite.formulations import applicable_formulations

    assert "conventional" in applicable_formulations(lifting_problem())
    assert "conventional" in applicable_formulations(step_problem())
    gait = Conventional(step_problem(), 11)
    assert gait.free_initial_state and gait.nz == gait.nu * 11 + 2 * gait.n


def test_a_failed_nested_row_on_the_arm_diagnoses_the_instability():
    """From the minimum-jerk guess on 11 points the replay of the starting torques leaves the motion:
    the row is a real attempt whose message names how far the recursion got and the growth rate."""
    from dynopt_lite.compare import solve_row

    row, solution = solve_row("arm", "conventional", "scipy", nodes=11)
    assert row["formulation"] == "conventional"
    if not row["success"]:
        assert "grows at up to" in row["message"] and "1/s" in row["message"], row["message"]
