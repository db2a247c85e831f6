"""The error estimate over the whole state (q, qd, x) of models with first-order states, against the true
error: Hager's problem (one first-order state, no coordinates; the exact response to each solution's own
control by quadrature, and the closed-form optimum) and the oscillator driven through
:class:`~dynopt_lite.models.activation.ForceActivation` (simulation mode, against a tight-tolerance
re-simulation)."""

import sys
from functools import cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.error_estimate import estimate_error
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.formulations import formulation_entry
from dynopt_lite.models.activation import ForceActivation
from dynopt_lite.models.oscillator import Oscillator
from dynopt_lite.simulation import simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "formulations"))
from test_first_order import hager_problem, hager_state  # noqa: E402

GRIDS = (11, 21, 41, 81)
FORMULATIONS = ("tr", "hs", "cd", "newmark", "hermite", "spline")
#: below this the estimate is at its round-off floor (the module docstring's round-off paragraph)
ROUND_OFF = 1e-10


def _observed_orders(values):
    values = np.asarray(values)
    above = values > ROUND_OFF
    pairs = above[:-1] & above[1:]
    return np.log2(values[:-1] / values[1:])[pairs]


def _assert_tracks_at_order(formulation, estimated, true):
    ratio = estimated / true
    assert np.all((ratio > 0.1) & (ratio < 10)), (formulation, ratio)
    orders = _observed_orders(estimated)
    assert orders.size >= 2, (formulation, estimated)
    assert np.all(np.abs(orders - formulation_entry(formulation).order) < 0.5), (formulation, orders)


def _hager_response(solution):
    """x at the nodes of x' = x / 2 + u_I(t), x(0) = 1, for the solution's own control u_I: x(t) =
    e^(t/2) (1 + int_0^t e^(-s/2) u_I(s) ds), the integral by 8 Gauss points per interval (u_I is a
    polynomial of degree <= 2 on each)."""
    t = solution.t
    s, w = np.polynomial.legendre.leggauss(8)
    s, w = (s + 1) / 2, w / 2
    h = np.diff(t)
    points = t[:-1, None] + h[:, None] * s
    u = solution.interpolant(points.ravel())[3][0].reshape(points.shape)
    integrals = np.concatenate([[0.0], np.cumsum(h * ((np.exp(-points / 2) * u) @ w))])
    return np.exp(t / 2) * (1.0 + integrals)


@cache
def hager_run(formulation):
    """The estimate's maximum, the true error against the exact response to the solution's own control,
    and the error against the closed-form optimum, on each grid (relative to the estimate's scale)."""
    estimated, true, optimal = [], [], []
    for nodes in GRIDS:
        solution = dl.solve(hager_problem(), formulation, nodes)
        assert solution.success, solution.message
        estimate = solution.error_estimate()
        scale = estimate.state_scale[0]
        estimated.append(estimate.max())
        true.append(np.abs(solution.x[0] - _hager_response(solution)).max() / scale)
        optimal.append(np.abs(solution.x[0] - hager_state(solution.t)).max() / scale)
    return np.array(estimated), np.array(true), np.array(optimal)


def activation_problem():
    """The oscillator under F0 sin(omega t) and an actuator force x that relaxes (tau_a = 0.5 s) from 0
    toward its excitation of 1 N, from q(0) = 0.1 m, qd(0) = -0.2 m/s, over 4 s."""
    model = ForceActivation(Oscillator(actuated=True), time_constant=0.5)
    return dl.Problem(model, 4.0, initial_state=([0.1], [-0.2], [0.0]), force_start=[1.0], name="activated")


@cache
def activation_reference():
    return simulate(activation_problem(), rtol=1e-13, atol=1e-15, max_step=1e-3)


@cache
def activation_run(formulation):
    problem, reference = activation_problem(), activation_reference()
    estimated, true = [], []
    for nodes in GRIDS:
        solution = dl.simulate_formulation(problem, formulation, nodes)
        assert solution.success, solution.message
        estimate = solution.error_estimate()
        q, qd, _, _ = reference(solution.t)
        error = np.vstack([solution.q - q, solution.qd - qd, solution.x - reference.states(solution.t)])
        estimated.append(estimate.max())
        true.append(float((np.abs(error) / estimate.state_scale[:, None]).max()))
    return np.array(estimated), np.array(true)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_estimate_tracks_hagers_true_error_at_the_methods_order(formulation):
    estimated, true, _ = hager_run(formulation)
    print(f"{formulation}: estimate {estimated}, true {true}, orders {_observed_orders(estimated)}")
    _assert_tracks_at_order(formulation, estimated, true)


def test_hagers_error_against_the_optimum_includes_the_controls():
    """Against the closed-form optimum the state's error also holds the control's (an optimality error,
    outside the estimate's scope, see the module docstring): TR's estimate is still within a factor of
    10 of it, HS's, which measures HS's dynamics exactly, is far below it, at the same order."""
    estimated, _, optimal = hager_run("tr")
    ratio = estimated / optimal
    assert np.all((ratio > 0.1) & (ratio < 10)), ratio
    estimated, _, optimal = hager_run("hs")
    ratio = estimated[:3] / optimal[:3]
    assert np.all(ratio < 0.1), ratio
    assert np.all(np.abs(np.log2(optimal[:-1] / optimal[1:]) - 4) < 0.5), optimal


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_estimate_tracks_the_activated_oscillators_true_error_at_the_methods_order(formulation):
    estimated, true = activation_run(formulation)
    print(f"{formulation}: estimate {estimated}, true {true}, orders {_observed_orders(estimated)}")
    _assert_tracks_at_order(formulation, estimated, true)


@pytest.mark.parametrize("formulation", ("tr", "hs"))
def test_fields_cover_the_first_order_states(formulation):
    problem = activation_problem()
    solution = dl.simulate_formulation(problem, formulation, 21)
    estimate = solution.error_estimate()
    N, n, nx = solution.nodes - 1, problem.model.n, problem.model.nx
    m = 2 * n + nx
    assert estimate.names == ("q", "q_dot", "u")
    assert estimate.residual.shape == estimate.kinematic.shape == (n, N)
    assert estimate.state_residual.shape == (nx, N) and estimate.rate_scale.shape == (nx,)
    assert estimate.local_error.shape == (m, N) and estimate.global_error.shape == (m, N + 1)
    assert estimate.state_scale.shape == (m,)
    # the actuator force relaxes from 0 toward 1 N: its scale is its largest nodal value, its rate
    # scale the largest |g| = |e - x| / tau_a, 2 N/s at t = 0
    assert estimate.state_scale[2] == pytest.approx(np.abs(solution.x).max())
    assert estimate.rate_scale[0] == pytest.approx(2.0)
    np.testing.assert_allclose(estimate.relative_state_residual, estimate.state_residual / 2.0)
    # the first-order residual is that of the interpolant's own x: nonzero between the nodes, and it
    # falls with the grid
    finer = dl.simulate_formulation(problem, formulation, 41).error_estimate()
    assert 0 < finer.state_residual.max() < estimate.state_residual.max()


def test_a_jump_of_the_state_interpolant_is_charged_to_its_interval():
    """Hager's x' = x / 2 + u with u = 0 on a graded grid: the exact x = e^(t/2) as interpolant has a
    zero estimate (to the round-off floor); an interpolant that jumps at node k + 1 to the exact
    trajectory from another initial value is charged to interval k alone, and the propagated error
    after it is the difference of the two trajectories."""
    problem = hager_problem()
    t = np.linspace(0.0, 1.0, 41) ** 2
    k, shift = 30, 1e-4

    def solution_of(states):
        def motion(times):
            times = np.atleast_1d(times)
            empty = np.zeros((0, times.size))
            return empty, empty, empty, np.zeros((1, times.size))

        x = states(t)
        empty = np.zeros((0, t.size))
        return SimpleNamespace(
            problem=problem, t=t, q=empty, qd=empty, qdd=empty, u=np.zeros((1, t.size)), x=x,
            design_vector=np.zeros(0), interpolant=motion, states=states,
        )  # fmt: skip

    def exact(times, start=1.0):
        return start * np.exp(np.atleast_1d(times) / 2)[None]

    assert estimate_error(solution_of(exact)).max() < ROUND_OFF

    def jumping(times):
        times = np.atleast_1d(times)
        return np.where(times >= t[k + 1], exact(times, 1.0 + shift), exact(times))

    estimate = estimate_error(solution_of(jumping))
    assert int(np.argmax(estimate.local_error[0])) == k
    assert estimate.local_error[0, k] == pytest.approx(shift * np.exp(t[k + 1] / 2), rel=1e-6)
    assert np.delete(estimate.local_error, k, axis=1).max() < ROUND_OFF
    difference = exact(t) - exact(t, 1.0 + shift)
    assert np.max(np.abs(estimate.global_error[:, k + 1 :] - difference[:, k + 1 :])) < 1e-6 * shift
    assert np.max(np.abs(estimate.global_error[:, : k + 1])) < ROUND_OFF


def test_a_state_only_model_has_empty_equation_rows():
    solution = dl.solve(hager_problem(), "hs", 11)
    estimate = solution.error_estimate()
    assert estimate.names == ("x",)
    assert estimate.residual.shape == estimate.kinematic.shape == (0, 10)
    assert estimate.equation_scale.shape == (0,)
    assert estimate.local_error.shape == (1, 10) and estimate.global_error.shape == (1, 11)
    assert estimate.global_error[0, 0] == 0.0


def test_models_without_first_order_states_keep_an_empty_state_residual():
    estimate = dl.solve(isolator_problem(), "tr", 21).error_estimate()
    assert estimate.state_residual.shape == (0, 20) and estimate.rate_scale.shape == (0,)
    assert estimate.names == ("q", "q_dot")


@pytest.mark.parametrize("tolerance", (1e-10, 1e-11))
def test_refine_reaches_its_tolerance_on_hagers_problem_with_hs(tolerance):
    start = dl.solve(hager_problem(), "hs", 11)
    assert start.error_estimate().per_interval.max() > tolerance
    refined = dl.refine(start, tolerance)
    assert refined.refinement.status == "converged", refined.refinement.rounds
    assert refined.success and refined.error_estimate().per_interval.max() <= tolerance
    assert refined.nodes > start.nodes
    # the refined state is closer to the exact response to its control, and to the optimum
    assert np.abs(refined.x[0] - _hager_response(refined)).max() < np.abs(start.x[0] - _hager_response(start)).max()
    assert np.abs(refined.x[0] - hager_state(refined.t)).max() < np.abs(start.x[0] - hager_state(start.t)).max()
    via_solve = dl.solve(hager_problem(), "hs", 11, mesh_tolerance=tolerance)
    assert via_solve.refinement.status == "converged" and via_solve.nodes == refined.nodes
