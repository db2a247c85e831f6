"""First-order states x' = g(t, q, qd, x, u, p) in every simultaneous formulation.

Hager's problem (W. W. Hager, Runge-Kutta methods in optimal control and the transformed adjoint
system, Numer. Math. 87, 2000): a model with one first-order state and no coordinates,

    minimize 1/2 int_0^1 (u^2 + 2 x^2) dt,   x' = x/2 + u,   x(0) = 1,

J* = (e^3 - 1) / (e^3 + 2) = 0.864164497769, x*(t) = (2 e^{3t} + e^3) / (e^{3t/2} (2 + e^3)).
TR, CD, Newmark and Spline discretize x by the trapezoidal rule (second order), HS and Hermite by
Hermite-Simpson (fourth order): :mod:`dynopt_lite.formulations.first_order`. Measured errors of J
(IPOPT): TR 5.0e-3, 1.3e-3, 3.4e-4, 8.6e-5 on 11/21/41/81 points (orders 1.92, 1.96, 1.98); HS 5.8e-7,
3.6e-8, 2.3e-9, 1.4e-10 (orders 4.00, 4.00, 4.00); Hermite -9.3e-8 ... -2.4e-11 (3.96, 3.99, 4.00).

The arm with first-order torque activation (tau_a = 40 ms, :func:`dynopt_lite.examples.arm.lifting_problem`)
is the human-model example: it solves, verifies, and its torques follow the activation dynamics along
the re-simulation.
"""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import xp
from dynopt_lite.examples.arm import initial_guess, lifting_problem, resimulate_windows
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.formulations import first_order, formulation_entry
from dynopt_lite.formulations.base import Layout
from dynopt_lite.formulations.hermite import GAUSS_POINTS
from dynopt_lite.models.activation import ForceActivation
from dynopt_lite.models.arm import inverse_dynamics
from dynopt_lite.models.base import Model
from dynopt_lite.models.oscillator import Oscillator
from dynopt_lite.simulation import simulate_windows

J_STAR = (np.e**3 - 1) / (np.e**3 + 2)
GRIDS = (11, 21, 41, 81)
SECOND_ORDER = ("tr", "cd", "newmark", "spline")
FOURTH_ORDER = ("hs", "hermite")


class Hager(Model):
    """x' = x / 2 + u: one first-order state, one force, no coordinates."""

    name = "hager"
    state_names = ("x",)
    force_names = ("u",)
    parameters = {}

    def residual(self, t, q, qd, qdd, u, p, x=None):
        return xp.zeros(0, len(t), like=x)

    def state_derivative(self, t, q, qd, x, u, p):
        return xp.stack([x[0, :] / 2 + u[0, :]], like=x)


def hager_problem(initial=(1.0,)):
    return dl.Problem(
        Hager(),
        1.0,
        initial_state=(None, None, initial),
        cost=dl.Cost(integral=lambda r: 0.5 * (r.u[0, :] ** 2 + 2 * r.x[0, :] ** 2)),
        name="hager",
    )


def hager_state(t):
    return (2 * np.exp(3 * t) + np.e**3) / (np.exp(1.5 * t) * (2 + np.e**3))


def observed_orders(formulation):
    errors = np.array([abs(dl.solve(hager_problem(), formulation, nodes).cost - J_STAR) for nodes in GRIDS])
    return np.log2(errors[:-1] / errors[1:]), errors


@pytest.mark.parametrize("formulation, order, tolerance", [("tr", 2.0, 0.2), ("hs", 4.0, 0.3)])
def test_hager_observed_order(formulation, order, tolerance):
    orders, errors = observed_orders(formulation)
    print(f"{formulation}: errors {errors}, observed orders {orders}")
    assert np.all(np.abs(orders - order) < tolerance), (orders, errors)


@pytest.mark.parametrize("formulation", SECOND_ORDER + FOURTH_ORDER)
def test_hager_every_formulation_at_41_points(formulation):
    solution = dl.solve(hager_problem(), formulation, 41)
    assert solution.success, solution.message
    print(f"{formulation}: J - J* = {solution.cost - J_STAR:.3e}")
    assert abs(solution.cost - J_STAR) < 1e-3
    # the state at the grid and between it (the formulation's rule), against x*(t)
    accuracy = 1e-3 if formulation in SECOND_ORDER else 1e-6
    np.testing.assert_allclose(solution.x[0], hager_state(solution.t), atol=accuracy)
    between = np.linspace(0.0, 1.0, 161)
    np.testing.assert_allclose(solution.states(between)[0], hager_state(between), atol=accuracy)
    np.testing.assert_allclose(solution.states(solution.t), solution.x, atol=1e-12)


@pytest.mark.parametrize("formulation", SECOND_ORDER + FOURTH_ORDER)
def test_hager_backends_agree_and_verify(formulation):
    """The SciPy path (trust-constr, exact derivatives) reaches the CasADi path's discrete optimum, and
    the re-simulation of its forces verifies, the state included."""
    problem = hager_problem()
    casadi = dl.solve(problem, formulation, 11)
    scipy = dl.solve(problem, formulation, 11, backend="scipy")
    assert scipy.success, scipy.message
    assert abs(scipy.cost - casadi.cost) < 1e-8
    np.testing.assert_allclose(scipy.x, casadi.x, atol=1e-6)
    check = scipy.verify()
    assert check.verified, check.reason
    assert abs(check.cost - scipy.cost) < 1e-2 * scipy.cost


@pytest.mark.parametrize("formulation", SECOND_ORDER + FOURTH_ORDER)
def test_state_rows_derivatives(formulation):
    """The compiled and the complex-step Jacobians of the SciPy path agree on the state rows, and
    both match central differences at a random point."""
    problem = dl.Problem(
        ForceActivation(Oscillator(actuated=True), 0.1),
        1.0,
        initial_state=([0.1], [0.0], [0.2]),
        cost=dl.Cost(integral=lambda r: r.x[0, :] ** 2 + r.u[0, :] ** 2),
    )
    transcription = formulation_entry(formulation)(problem, 7)
    names = {g.name for g in transcription.groups}
    expected = {"state_trapezoid"} if formulation in SECOND_ORDER else {"state_midpoint", "state_simpson"}
    assert expected <= names
    z = np.random.default_rng(3).standard_normal(transcription.layout.size)
    nlp = transcription.make_nlp(z, scaling=False)
    compiled = nlp.numeric("compiled").jacobian_unscaled(z).toarray()
    complex_step = nlp.numeric("complex-step").jacobian_unscaled(z).toarray()
    np.testing.assert_allclose(compiled, complex_step, atol=1e-10)
    step, column = 1e-6, transcription.layout.blocks["x"].start + 2

    def stacked(w):
        terms, g = transcription.evaluate(w)
        return np.concatenate([np.ravel(terms), np.ravel(g)])

    plus, minus = z.copy(), z.copy()
    plus[column] += step
    minus[column] -= step
    np.testing.assert_allclose(compiled[:, column], (stacked(plus) - stacked(minus)) / (2 * step), atol=1e-6)


@pytest.mark.parametrize("formulation", SECOND_ORDER + FOURTH_ORDER)
def test_coupled_orders_in_simulation_mode(formulation):
    """An oscillator driven through force activation (x' = (e - x) / tau_a, the force x in the
    equation of motion), simulated by each formulation's square system: q and x at the grid points
    converge at the formulation's order (measured: TR, Newmark 1.99, 2.00; CD, Spline 2.00, 2.00; HS,
    Hermite 3.98, 4.00 on 51/101/201 points)."""
    problem = dl.Problem(
        ForceActivation(Oscillator(actuated=True), 0.2), 4.0, initial_state=([0.1], [0.0], [0.0]), force_start=[1.0]
    )
    reference = dl.simulate(problem, rtol=1e-12, atol=1e-14)
    errors = []
    for nodes in (51, 101, 201):
        solution = dl.simulate_formulation(problem, formulation, nodes)
        assert solution.success, solution.message
        q_error = np.max(np.abs(solution.q - reference(solution.t)[0]))
        errors.append(max(q_error, np.max(np.abs(solution.x - reference.states(solution.t)))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"{formulation}: errors {errors}, orders {orders}")
    expected = 2.0 if formulation in SECOND_ORDER else 4.0
    assert np.all(np.abs(orders - expected) < 0.2), (orders, errors)


class Clock(Model):
    """x' = d/dt t^power: a first-order state whose exact solution is x = t^power."""

    name = "clock"
    state_names = ("x",)
    parameters = {}

    def __init__(self, power):
        self.power = power

    def residual(self, t, q, qd, qdd, u, p, x=None):
        return np.zeros((0, len(t)))

    def state_derivative(self, t, q, qd, x, u, p):
        return self.power * np.asarray(t, dtype=float)[None, :] ** (self.power - 1)


def rule_on_grid(power, t):
    """The two rules' defects for x = t^power on the grid ``t`` (given per-interval widths)."""
    grid = type("Grid", (), {})()
    grid.model, grid.t, grid.layout = Clock(power), np.asarray(t, dtype=float), Layout()
    grid.layout.add("x", 1, len(t))
    grid.layout.add("x_mid", 1, len(t) - 1)
    t_mid = (grid.t[:-1] + grid.t[1:]) / 2
    z = grid.layout.pack({"x": grid.t[None] ** power, "x_mid": t_mid[None] ** power})
    empty, none = np.zeros((0, len(t))), None
    node, mid = (empty, empty, empty, none), (t_mid, empty[:, 1:], empty[:, 1:], none)
    trapezoid = first_order.trapezoidal(grid, z, {}, node)[0][1]
    midpoint, simpson = (vec for _, vec, _ in first_order.hermite_simpson(grid, z, {}, node, mid))
    return trapezoid, midpoint, simpson


NON_UNIFORM = np.array([0.0, 0.1, 0.35, 0.4, 0.8, 1.0])


def test_rules_on_a_non_uniform_grid():
    """Each rule uses its own interval's width: trapezoidal exact for quadratics (defect -h_k^3 / 2 for
    t^3), Hermite-Simpson exact for cubics (and no further); Hermite's cubic values exact for cubics."""
    h = np.diff(NON_UNIFORM)
    trapezoid, midpoint, simpson = rule_on_grid(2, NON_UNIFORM)
    np.testing.assert_allclose(trapezoid, 0.0, atol=1e-15)
    trapezoid, midpoint, simpson = rule_on_grid(3, NON_UNIFORM)
    np.testing.assert_allclose(trapezoid, -(h**3) / 2, atol=1e-15)
    np.testing.assert_allclose(midpoint, 0.0, atol=1e-15)
    np.testing.assert_allclose(simpson, 0.0, atol=1e-15)
    assert np.max(np.abs(rule_on_grid(4, NON_UNIFORM)[1])) > 1e-6  # the cubic Hermite midpoint
    assert np.max(np.abs(rule_on_grid(5, NON_UNIFORM)[2])) > 1e-6  # Simpson's rule, exact to degree 3 in g
    t, t_mid = NON_UNIFORM, (NON_UNIFORM[:-1] + NON_UNIFORM[1:]) / 2
    q_m, qd_m = first_order.cubic_midpoint(t, t[None] ** 3, 3 * t[None] ** 2)
    np.testing.assert_allclose(q_m[0], t_mid**3, atol=1e-15)
    np.testing.assert_allclose(qd_m[0], 3 * t_mid**2, atol=1e-14)
    points = (t[:-1, None] + h[:, None] * GAUSS_POINTS[None, :]).ravel()
    cubic = first_order.cubic_points(t, t[None] ** 3, 3 * t[None] ** 2, GAUSS_POINTS)
    np.testing.assert_allclose(cubic[0], points**3, atol=1e-15)


def test_initial_values_by_name_and_simulation():
    """x0 as a mapping equals x0 as an array; the reference simulation integrates x' = g (u = 0:
    x = e^{t/2})."""
    problem = hager_problem()
    by_name = hager_problem({"x": 1.0})
    np.testing.assert_array_equal(by_name.initial_states, problem.initial_states)
    trajectory = dl.simulate(problem)
    times = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(trajectory.states(times)[0], np.exp(times / 2), rtol=1e-8)


def test_models_without_states_unchanged():
    oscillator = Oscillator()
    assert oscillator.nx == 0 and oscillator.state_names == ()
    solution = dl.solve(isolator_problem(), "hs", 21)
    assert solution.x is None and not hasattr(solution.interpolant, "states")


# -- the human model: the arm with first-order torque activation ---------------------------------
TIME_CONSTANT = 0.04  # s
ARM_NODES = 25  # the grid check's count for the activated arm's fastest mode at the static start


@pytest.fixture(scope="module")
def activated_arm():
    problem = lifting_problem(activation=TIME_CONSTANT)
    return problem, dl.solve(problem, "newmark", ARM_NODES, initial_guess=initial_guess(problem))


def test_activated_arm_problem(activated_arm):
    problem, _ = activated_arm
    model = problem.model
    assert model.nx == model.nu == 9 and model.parameters["activation_time_constant"] == TIME_CONSTANT
    hold = inverse_dynamics(problem.initial_state[0], np.zeros(9), np.zeros(9), 2.0, model=model.base)
    np.testing.assert_allclose(problem.initial_states, np.ravel(hold))


def test_activated_arm_solves_and_verifies(activated_arm):
    problem, solution = activated_arm
    assert solution.success, solution.message
    check = solution.verify()
    print(f"activated arm, newmark {ARM_NODES}: cost {solution.cost:.6g}; {check.reason}")
    assert check.verified, check.reason
    # the activation dynamics hold along the re-simulation: the re-simulated torques (x' = (e - x)/tau_a
    # integrated under the solution's excitations) follow the solution's own, within 1 % of the limits
    times = np.linspace(0.0, problem.horizon, 401)
    limits = problem.state_bounds[1][:, None]
    simulated, planned = check.trajectory.states(times), solution.states(times)
    assert np.max(np.abs(simulated - planned) / limits) < 0.01
    # and they lag the excitations: the torque rate is (e - x) / tau_a, bounded by the cost's rate term
    excitation = solution(times)[3]
    rate = (excitation - planned) / TIME_CONSTANT
    assert np.max(np.abs(rate) / limits) < 10.0
    np.testing.assert_allclose(simulated[:, 0], problem.initial_states, atol=1e-9)


def test_activated_arm_windows_integrate_the_torques_as_states(activated_arm):
    """resimulate_windows with activation: the torques are states driven by the excitations (u). Its
    windows, one per interval, end where the library's generic windowed re-simulation of the same
    ODE from the same grid states ends, and the last one at the target."""
    problem, solution = activated_arm
    intervals = ARM_NODES - 1
    check = resimulate_windows(solution, windows=intervals)
    force = lambda t: solution.interpolant(t)[3]  # noqa: E731
    starts = np.arange(intervals)
    generic = simulate_windows(
        problem, solution.design_vector, force, solution.t, solution.q, solution.qd, starts, grid_x=solution.x
    )
    ends = np.column_stack([segment(segment.t_end)[0][:, 0] for segment in generic.segments])
    generic_defect = float(np.max(np.abs(ends - solution.q[:, 1:])))
    print(
        f"activated arm windows: defect {check['state_defect']:.6g} rad (generic {generic_defect:.6g}); "
        f"grip {check['grip_distance']:.3g} m"
    )
    assert check["diverged"] == "" and check["grip_distance"] < 0.01
    assert check["state_defect"] == pytest.approx(generic_defect, rel=1e-4)


@pytest.mark.slow
def test_activated_arm_fourth_order_agrees(activated_arm):
    """HS (Hermite-Simpson for the torques) reaches the cost Newmark approaches, within the second-order
    error of Newmark on this grid."""
    problem, newmark = activated_arm
    hs = dl.solve(
        problem,
        "hs",
        ARM_NODES,
        initial_guess=initial_guess(problem),
        formulation_options={"accelerations": "variables"},
    )
    assert hs.success, hs.message
    assert hs.verify().verified
    assert abs(hs.cost - newmark.cost) < 0.03 * hs.cost
