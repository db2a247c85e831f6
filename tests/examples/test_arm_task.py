"""The lifting task of the 9-DOF arm (docs/arm_9dof.md): builder, formulations, backends.

Grid convergence of the regularized effort J, measured with IPOPT from the minimum-jerk guess at 21,
41 and 81 nodes: TR (= Newmark) 0.0373988, 0.0371121, 0.0370380 (error ratios 3.9, 4.0: second
order); CD 0.0368088, 0.0369619, 0.0370000; Spline 0.0372075, 0.0370627, 0.0370254; HS 0.0370106,
0.0370120, 0.0370126; Hermite 0.0370151, 0.0370121 (21, 41). Richardson extrapolation of TR, CD and
Spline from 41 and 81 nodes gives J* = 0.037013 (0.0370133, 0.0370127, 0.0370130), which the
fourth-order HS and Hermite match to 3e-5 relative. Relative errors at 21 nodes: TR +1.04 %,
Spline +0.53 %, CD -0.55 %, HS -0.007 %, Hermite +0.006 %. The tolerances are about twice those for
the second-order formulations (2 %) and several times those for HS and Hermite (0.05 %, which also
covers the 3e-5 uncertainty of J*): tight enough that a transcription error of the order of the
leading error term shows, loose enough for IPOPT's tolerance (1e-8) and platform round-off, which move
J by less than 1e-7 relative.

The arm is open-loop unstable along the optimal motion (the linearization has real eigenvalues of
20-25 1/s: the load sits on the axis of the almost inertia-free forearm rotation), so a re-simulation
of the optimal torques over the whole second, as Solution.verify() does, amplifies any error by about
e^20 and lands decimetres from the target whatever the formulation or grid. The grip check below
re-simulates in 0.1 s windows started from the grid states (amplification about e^2.5).
"""

import casadi as ca
import numpy as np
import pytest

from dynopt_lite import api
from dynopt_lite.examples.arm import (
    EFFORT_REFERENCE,
    TARGET,
    lifting_problem,
    minimum_jerk,
    open_loop_growth_rates,
    resimulate_windows,
    target_grip,
    target_posture,
)
from dynopt_lite.models.arm import grip_position, inverse_dynamics

NODES = 21
EFFORT_LIMIT = EFFORT_REFERENCE  # J* by Richardson extrapolation (see the module docstring), s
EFFORT_RTOL_21 = 0.02  # second-order formulations at 21 nodes: measured <= 1.04 %
EFFORT_RTOL_FOURTH_21 = 5e-4  # HS and Hermite at 21 nodes: measured 0.007 % and 0.006 %
GRIP_TOLERANCE = 0.01  # m, the task's 1 cm
VARIABLES = {"accelerations": "variables"}
#: the formulations of the ``solutions`` fixture (tests/examples/conftest.py), IPOPT at 21 nodes; TR and HS
#: with accelerations as variables
SOLVED = {"tr": VARIABLES, "newmark": None, "cd": None, "spline": None, "hs": VARIABLES, "hermite": None}


@pytest.fixture(scope="module")
def problem():
    return lifting_problem()


# -- the builder -------------------------------------------------------------------------------
def test_problem_layout(problem):
    arm = problem.model
    assert problem.horizon == 1.0 and problem.model.parameters["load_mass"] == 2.0
    np.testing.assert_array_equal(problem.force_bounds[1], arm.torque_limits)
    np.testing.assert_array_equal(problem.force_bounds[0], -arm.torque_limits)
    np.testing.assert_array_equal(problem.initial_state[0], arm.task["q_initial"])
    names = [bc.name for bc in problem.all_boundary_conditions]
    assert names == ["initial_state", "final_state", "final_grip_position"]
    (joint_range,) = problem.path_constraints
    assert joint_range.name == "joint_range" and joint_range.size == 9
    np.testing.assert_allclose(target_grip(problem), TARGET, atol=1e-15)
    np.testing.assert_allclose(target_grip(lifting_problem(target=(0.3, -0.1, 0.2))), (0.3, -0.1, 0.2), atol=1e-15)


def test_bad_arguments():
    with pytest.raises(ValueError, match="target"):
        lifting_problem(target=(0.4, 0.1))
    with pytest.raises(ValueError, match="acceleration_weight"):
        lifting_problem(acceleration_weight=-1.0)


def test_grip_condition_numpy_and_casadi(problem):
    """The boundary condition is written once and evaluates identically on NumPy and CasADi."""
    (bc,) = problem.boundary_conditions
    q = np.random.default_rng(3).uniform(problem.model.lower, problem.model.upper)
    zeros = np.zeros(9)
    numeric = bc.fn(zeros, zeros, q, zeros, problem.model.parameters)
    np.testing.assert_allclose(numeric, grip_position(q) - np.array(TARGET), atol=1e-15)
    q_sym = ca.SX.sym("q", 9)
    symbolic = ca.Function("bc", [q_sym], [bc.fn(ca.DM(zeros), ca.DM(zeros), q_sym, ca.DM(zeros), {})])
    np.testing.assert_allclose(np.ravel(symbolic(q).full()), numeric, atol=1e-12)


def test_target_posture_reaches_target(problem):
    q = target_posture(problem)
    assert np.linalg.norm(grip_position(q) - np.array(TARGET)) < 1e-4
    assert np.all(q >= problem.model.lower) and np.all(q <= problem.model.upper)


def test_minimum_jerk_guess_is_consistent(problem, guess):
    """Rest to rest, ends on the posture, torques by inverse dynamics within the limits."""
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd, u = guess(t)
    np.testing.assert_allclose(q[:, 0], problem.initial_state[0], atol=1e-15)
    np.testing.assert_allclose(qd[:, [0, -1]], 0.0, atol=1e-12)
    assert np.linalg.norm(grip_position(q[:, -1]) - np.array(TARGET)) < 1e-4
    assert np.all(np.abs(u) <= problem.force_bounds[1][:, None])
    np.testing.assert_allclose(u, inverse_dynamics(q, qd, qdd), atol=1e-12)
    path = minimum_jerk(np.zeros(9), np.ones(9), 2.0, 0.0)
    _, qd_mid, qdd_mid, _ = path(np.array([1.0]))
    np.testing.assert_allclose(qd_mid, 15 / 8 / 2.0, rtol=1e-14)  # peak speed of the quintic
    np.testing.assert_allclose(qdd_mid, 0.0, atol=1e-14)


# -- the optimum across formulations ------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ["tr", "newmark", "cd", "spline", "hs", "hermite"])
def test_solves_and_satisfies_constraints_at_grid(solutions, name):
    solution = solutions[name]
    assert solution.success, solution.summary()
    assert solution.violations["final_grip_position"] < 1e-6
    assert solution.violations["joint_range"] < 1e-6
    assert np.linalg.norm(grip_position(solution.q[:, -1]) - np.array(TARGET)) < 1e-6
    np.testing.assert_allclose(solution.qd[:, -1], 0.0, atol=1e-6)


@pytest.mark.parametrize(
    "name, rtol",
    [
        ("tr", EFFORT_RTOL_21),
        ("newmark", EFFORT_RTOL_21),
        ("cd", EFFORT_RTOL_21),
        ("spline", EFFORT_RTOL_21),
        ("hs", EFFORT_RTOL_FOURTH_21),
        ("hermite", EFFORT_RTOL_FOURTH_21),
    ],
)
@pytest.mark.slow
def test_effort_agrees_across_formulations(solutions, name, rtol):
    assert solutions[name].cost == pytest.approx(EFFORT_LIMIT, rel=rtol)


@pytest.mark.slow
def test_newmark_average_acceleration_is_trapezoidal(solutions):
    """Newmark (beta = 1/4, gamma = 1/2) and TR with accelerations as variables: one NLP."""
    tr, newmark = solutions["tr"], solutions["newmark"]
    assert newmark.cost == pytest.approx(tr.cost, rel=1e-8)
    np.testing.assert_allclose(newmark.q, tr.q, atol=1e-6)
    np.testing.assert_allclose(newmark.u, tr.u, atol=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tr", "cd", "spline", "hs", "hermite"])
def test_resimulated_grip_within_1cm(solutions, name):
    """The optimal torques, re-simulated in 0.1 s windows from the grid states, end within 1 cm."""
    check = resimulate_windows(solutions[name], windows=10)
    assert check["grip_distance"] < GRIP_TOLERANCE
    assert check["final_speed"] < 0.5


@pytest.mark.slow
def test_open_loop_replay_is_unstable(solutions):
    """Why verify() cannot confirm the grip: errors grow like exp(20 t) without feedback."""
    rates = open_loop_growth_rates(solutions["tr"])
    assert rates.min() > 10.0


@pytest.mark.slow
def test_windowed_resimulation_validates_input(solutions):
    with pytest.raises(ValueError, match="windows"):
        resimulate_windows(solutions["tr"], windows=3)


# -- the SciPy path ----------------------------------------------------------------------------
def test_scipy_agrees_with_casadi(problem, guess):
    """The SciPy path (NumPy evaluation, complex-step derivatives) accepts IPOPT's optimum at 6 nodes.

    A cold SciPy solve is far too slow for a test on this 9-DOF model (measured at 11 nodes, TR:
    trust-constr 60 iterations in 17 min, SLSQP 145 iterations in 10 min, both to within 4e-6 of
    IPOPT's effort): SLSQP is started from IPOPT's solution instead and must stay there.
    """
    casadi = api.solve(problem, "cd", 6, initial_guess=guess)
    scipy = api.solve(problem, "cd", 6, backend="scipy", solver="slsqp", initial_guess=casadi)
    assert casadi.success and scipy.success, scipy.summary()
    assert scipy.stats["iterations"] <= 10
    assert scipy.cost == pytest.approx(casadi.cost, rel=1e-5)
    np.testing.assert_allclose(scipy.q, casadi.q, atol=2e-3)
    np.testing.assert_allclose(scipy.u, casadi.u, atol=2e-3)
