"""The periodic step of the five-link walker (dynopt_lite.examples.gait, benchmark gait_5link).

Fast checks of the problem's pieces (periodicity through the heel-strike map, landing, the mirror
identity that forbids constraining the initial foot, both backends' array types), then one IPOPT solve
per formulation at 81 nodes (about 1-3 s each), compared with each other and with a converged reference.

Reference and tolerances (measured with IPOPT, tol 1e-8, from :func:`initial_guess`): HS at 161 and
321 nodes gives J = 1210.8334 and 1210.8350 N^2 m^2 s, so J* = 1210.835 +- 0.002. Relative errors
(J_N - J*) / J* observed at 41 / 81 / 161 / 321 nodes:

    tr, newmark   -2.5e-3  -4.5e-4  -9.4e-5  -2.1e-5   (second order)
    hs            -2.6e-4  -1.7e-5  -1.3e-6      -     (fourth order)
    cd            -2.2e-2  -5.7e-3  -1.4e-3  -3.6e-4   (second order)
    hermite       +1.4e-4  +8.9e-6  +3.0e-7      -     (fourth order: Gauss quadrature of the cost)
    spline        -8.7e-3  -2.1e-3  -5.3e-4  -1.3e-4   (second order)

The bounds below are about three times the measured error at 81 nodes (a halving of h changes the
errors of the second-order methods by the observed factor 4, so a regression in a formulation's
order or a wrong quadrature weight breaks them), and all formulations must agree with HS within 1 %
(the largest measured gap, CD, is 0.57 %). The Hermite row was re-measured after its cost moved from
the trapezoidal rule at the nodes to Gauss quadrature (before: +4.8e-3 and +1.4e-3 at 41 and 81 nodes).
"""

import casadi as ca
import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.gait import (
    ADMISSIBILITY_CHECKS,
    EFFORT_REFERENCE,
    MAX_KNEE_FLEXION,
    admissibility,
    double_support,
    guess_trajectory,
    initial_guess,
    resimulation_check,
    step_problem,
)

NODES = 81
REFERENCE_COST = EFFORT_REFERENCE  # N^2 m^2 s, HS at 161 and 321 nodes
#: |J_N - J*| / J* bounds at 81 nodes (about 3x the measured error; see the module docstring)
COST_TOLERANCE = {"hs": 1e-4, "tr": 1.5e-3, "newmark": 1.5e-3, "cd": 1.5e-2, "hermite": 3e-5, "spline": 6e-3}
AGREEMENT = 0.01  # every formulation within 1 % of HS at 81 nodes
FORMULATION_OPTIONS = {"hs": {"accelerations": "variables"}, "tr": {"accelerations": "variables"}}
#: the formulations of the ``solutions`` fixture (tests/examples/conftest.py), IPOPT at 81 nodes
SOLVED = {name: FORMULATION_OPTIONS.get(name) for name in COST_TOLERANCE}


@pytest.fixture(scope="module")
def problem():
    return step_problem()


def _bc(problem, name):
    return next(bc for bc in problem.all_boundary_conditions if bc.name == name)


def _random_state(seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.6, 0.6, 5), rng.uniform(-3.0, 3.0, 5)


# -- the problem --------------------------------------------------------------------------------
def test_horizon_bounds_and_groups(problem):
    assert problem.horizon == pytest.approx(0.5)
    assert step_problem(0.6, 1.5).horizon == pytest.approx(0.4)
    assert problem.initial_state is None and problem.final_state is None
    np.testing.assert_allclose(problem.force_bounds[1], [150, 250, 250, 250, 250])
    np.testing.assert_allclose(problem.force_bounds[0], -problem.force_bounds[1])
    assert [bc.name for bc in problem.all_boundary_conditions] == ["periodicity", "landing"]
    assert [pc.name for pc in problem.path_constraints] == ["foot_clearance", "knee_flexion"]
    constrained = step_problem(admissibility_constraints=True)
    names = {g.name for g in [*constrained.all_boundary_conditions, *constrained.path_constraints]}
    assert {"impulse_friction", "impulse_up", "foot_arrival", "trailing_takeoff", "stance_force"} <= names


@pytest.mark.parametrize(
    "kwargs, error",
    [
        ({"step_length": -0.6}, ValueError),
        ({"speed": 0.0}, ValueError),
        ({"speed": float("nan")}, ValueError),
        ({"step_length": "0.6"}, TypeError),
    ],
)
def test_bad_input_names_the_field(kwargs, error):
    with pytest.raises(error, match=next(iter(kwargs))):
        step_problem(**kwargs)


def test_relabelling_mirrors_the_swing_foot(problem):
    """p_swing(relabel q) = -p_swing(q): periodicity plus the final foot at (S, 0) already puts the
    trailing foot at (-S, 0) at t = 0, so constraining it too would be a dependent constraint."""
    model = problem.model
    q = np.random.default_rng(1).uniform(-1.0, 1.0, (5, 7))
    np.testing.assert_allclose(model.swing_foot_position(model.relabel(q)), -model.swing_foot_position(q), atol=1e-15)


def test_periodicity_condition_is_the_heel_strike_map(problem):
    model, bc = problem.model, _bc(problem, "periodicity")
    qT, qdT = _random_state()
    q0, qd0, _ = (np.asarray(v)[:, 0] for v in model.heel_strike(qT[:, None], qdT[:, None]))
    np.testing.assert_allclose(bc.fn(q0, qd0, qT, qdT, model.parameters), 0.0, atol=1e-12)
    residual = bc.fn(q0 + 0.01, qd0, qT, qdT, model.parameters)
    np.testing.assert_allclose(residual, np.r_[np.full(5, 0.01), np.zeros(5)], atol=1e-12)


def test_boundary_conditions_trace_in_casadi():
    """The same functions on CasADi symbols (the CasADi path) give the NumPy values."""
    constrained = step_problem(admissibility_constraints=True)
    model, bcs = constrained.model, constrained.all_boundary_conditions
    x = ca.SX.sym("x", 20)
    q0, qd0, qT, qdT = x[0:5], x[5:10], x[10:15], x[15:20]
    qTn, qdTn = _random_state(5)
    values = np.r_[_random_state(6)[0], _random_state(6)[1], qTn, qdTn]
    for bc in bcs:
        symbolic = ca.Function("bc", [x], [bc.fn(q0, qd0, qT, qdT, model.parameters)])
        numeric = bc.fn(values[0:5], values[5:10], values[10:15], values[15:20], model.parameters)
        np.testing.assert_allclose(
            symbolic(values).full().ravel(), np.ravel(numeric), rtol=1e-10, atol=1e-10, err_msg=bc.name
        )


def test_double_support_and_guess(problem):
    model = problem.model
    qT = double_support(model, 0.6)
    np.testing.assert_allclose(model.swing_foot_position(qT[:, None])[:, 0], [0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        _bc(problem, "landing").fn(qT[::-1], 0 * qT, qT, 0 * qT, model.parameters), 0.0, atol=1e-12
    )
    with pytest.raises(ValueError, match="step_length"):
        double_support(model, 2.0)
    t = np.linspace(0.0, problem.horizon, 101)
    q, qd, qdd, u = guess_trajectory(problem)(t)
    foot_height = model.swing_foot_position(q)[1]
    assert abs(foot_height[0]) < 1e-12 and abs(foot_height[-1]) < 1e-12
    assert foot_height.max() > 0.09 and foot_height.min() > -0.02  # dips 1.6 cm late in the step
    knees = model.joint_angles(q)[[1, 4]]
    assert knees.min() >= -1e-12 and knees.max() <= MAX_KNEE_FLEXION
    assert np.all(np.abs(u) <= problem.force_bounds[1][:, None] + 1e-9)
    np.testing.assert_allclose(np.gradient(q, t, axis=1)[:, 1:-1], qd[:, 1:-1], atol=2e-2)


# -- the optimum -------------------------------------------------------------------------------------
@pytest.mark.slow
def test_every_formulation_converges_periodic(solutions):
    for name, solution in solutions.items():
        assert solution.success, (name, solution.message)
        assert solution.violations["periodicity"] < 1e-8, name
        assert solution.violations["landing"] < 1e-8, name
    assert resimulation_check(solutions["hs"])["grid_periodicity_residual"] < 1e-8


@pytest.mark.slow
def test_costs_agree_within_measured_grid_convergence(solutions):
    reference = solutions["hs"].cost
    for name, solution in solutions.items():
        assert abs(solution.cost - REFERENCE_COST) / REFERENCE_COST < COST_TOLERANCE[name], (name, solution.cost)
        assert abs(solution.cost - reference) / reference < AGREEMENT, (name, solution.cost)
    # trapezoidal collocation with acceleration variables is Newmark's average-acceleration method
    assert solutions["tr"].cost == pytest.approx(solutions["newmark"].cost, rel=1e-8)


@pytest.mark.slow
def test_optimum_is_admissible(solutions):
    for name, solution in solutions.items():
        report = admissibility(solution)
        assert set(report["checks"]) == set(ADMISSIBILITY_CHECKS)
        assert report["admissible"], (name, report["checks"])
        assert report["impulse"][1] > 0 and report["arrival_velocity"][1] < 0
        assert report["max_stance_friction_ratio"] <= report["friction_coefficient"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hs", "hermite"])
def test_resimulated_step_lands_within_2_cm(solutions, name):
    """Fourth-order trajectories at 81 nodes: the open-loop re-simulation (an unstable walker: errors
    grow about 25-fold per 0.1 s late in the step) still lands within 2 cm (measured 1.7 mm, 1.0 mm),
    and the re-simulated end state maps back to the initial angles within 0.05 rad."""
    check = resimulation_check(solutions[name])
    assert check["landing_distance"] < 0.02, check
    assert check["periodicity_residual_q"] < 0.05, check  # measured 0.028 rad (hs), 0.013 rad


@pytest.mark.slow
def test_second_order_resimulation_needs_finer_grids(solutions):
    """TR at 81 nodes lands 12 cm off in re-simulation (measured) although its cost is within 0.05 %:
    the verification, not the cost, decides the grid for this unstable system."""
    assert resimulation_check(solutions["tr"])["landing_distance"] > 0.02


def test_eliminated_accelerations_give_the_same_optimum(problem, guess):
    eliminated = dl.solve(problem, "tr", 21, initial_guess=guess)
    variables = dl.solve(problem, "tr", 21, initial_guess=guess, formulation_options={"accelerations": "variables"})
    assert eliminated.success and variables.success
    assert eliminated.cost == pytest.approx(variables.cost, rel=1e-7)


def test_admissibility_constraints_repair_a_coarse_optimum(guess):
    """At 21 nodes the TR optimum lets the swing foot arrive moving up (measured vy = +0.40 m/s);
    imposing the admissibility conditions as constraints repairs it at a small cost increase."""
    free = dl.solve(step_problem(), "tr", 21, initial_guess=guess, formulation_options={"accelerations": "variables"})
    assert not admissibility(free)["checks"]["foot_arrival_downward"]
    constrained_problem = step_problem(admissibility_constraints=True)
    constrained = dl.solve(
        constrained_problem,
        "tr",
        21,
        initial_guess=initial_guess(constrained_problem),
        formulation_options={"accelerations": "variables"},
    )
    assert constrained.success, constrained.message
    report = admissibility(constrained)
    assert report["admissible"], report["checks"]
    assert constrained.cost >= free.cost - 1e-6
