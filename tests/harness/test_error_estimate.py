"""The error estimate along each formulation's interpolant against the true error on problems with
known solutions: the oscillator's closed form (simulation mode) and the double integrator's optimum."""

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.error_estimate import ErrorEstimate, estimate_error
from dynopt_lite.examples.double_integrator import double_integrator_problem, exact_solution
from dynopt_lite.examples.oscillator import simulation_problem
from dynopt_lite.formulations import SIMULTANEOUS, formulation_entry
from dynopt_lite.models import oscillator_exact

GRIDS = (21, 41, 81, 161)
HORIZON = 2.0  # of the double integrator, s


def _true_relative_error(solution, estimate, q_exact, qd_exact):
    """max over nodes and state rows of |x - x*| / w, with the estimate's state scale w."""
    error = np.vstack([solution.q - q_exact, solution.qd - qd_exact])
    return float((np.abs(error) / estimate.state_scale[:, None]).max())


@cache
def oscillator_run(formulation):
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    estimated, true = [], []
    for nodes in GRIDS:
        solution = dl.simulate_formulation(problem, formulation, nodes)
        assert solution.success, solution.message
        q, qd, _ = oscillator_exact(solution.t, q0, v0, **problem.model.parameters)
        estimate = solution.error_estimate()
        estimated.append(estimate.max())
        true.append(_true_relative_error(solution, estimate, q[None], qd[None]))
    return np.array(estimated), np.array(true)


@cache
def double_integrator_run(formulation):
    problem = double_integrator_problem(HORIZON)
    estimated, true = [], []
    for nodes in GRIDS:
        solution = dl.solve(problem, formulation, nodes, "casadi")
        assert solution.success, solution.message
        exact = exact_solution(solution.t, HORIZON)
        estimate = solution.error_estimate()
        estimated.append(estimate.max())
        true.append(_true_relative_error(solution, estimate, exact["x"][None], exact["xd"][None]))
    return np.array(estimated), np.array(true)


def _assert_tracks_at_order(formulation, estimated, true, order=None):
    ratio = estimated / true
    assert np.all((ratio > 0.1) & (ratio < 10)), (formulation, ratio)
    orders = np.log2(estimated[:-1] / estimated[1:])
    order = formulation_entry(formulation).order if order is None else order
    assert np.all(np.abs(orders - order) < 0.5), (formulation, orders)


@pytest.mark.parametrize("formulation", SIMULTANEOUS)
def test_estimate_tracks_the_oscillators_true_error_at_the_methods_order(formulation):
    _assert_tracks_at_order(formulation, *oscillator_run(formulation))


@pytest.mark.parametrize("formulation", ("tr", "cd", "newmark"))
def test_estimate_tracks_the_double_integrators_true_error_at_the_methods_order(formulation):
    _assert_tracks_at_order(formulation, *double_integrator_run(formulation))


@pytest.mark.parametrize("formulation", ("hs", "hermite"))
def test_estimate_is_at_round_off_where_the_optimum_is_exact(formulation):
    """The cubic optimum lies in the spaces of HS and Hermite: both errors are round-off."""
    estimated, true = double_integrator_run(formulation)
    assert np.all(true < 1e-12) and np.all(estimated < 1e-9), (estimated, true)


def test_estimate_measures_the_dynamics_not_the_optimality_of_the_control():
    """Spline's optimum is an exact trajectory of its own piecewise linear control (acceleration linear
    between the nodes, equal to u there), so the residual along it is round-off, while the control
    itself differs from the continuous optimum at second order: an error of optimality, which no
    residual of the equations of motion sees (see the module docstring's scope)."""
    estimated, true = double_integrator_run("spline")
    assert np.all(estimated < 1e-9)
    assert np.all(true > 1e-6) and np.all(np.diff(true) < 0)


def test_fields_have_the_documented_shapes_and_meanings():
    problem = simulation_problem()
    solution = dl.simulate_formulation(problem, "hs", 21)
    estimate = solution.error_estimate()
    N, n = solution.nodes - 1, problem.model.n
    assert isinstance(estimate, ErrorEstimate)
    assert np.array_equal(estimate.intervals[:, 0], solution.t[:-1])
    assert np.array_equal(estimate.intervals[:, 1], solution.t[1:])
    assert estimate.residual.shape == estimate.kinematic.shape == (n, N)
    assert estimate.local_error.shape == (2 * n, N) and estimate.global_error.shape == (2 * n, N + 1)
    assert estimate.equation_scale.shape == (n,) and np.all(estimate.equation_scale > 0)
    assert estimate.names == ("q", "q_dot")
    assert estimate.global_error[:, 0] == pytest.approx(0.0)
    worst = estimate.worst(3)
    assert [w[3] for w in worst] == sorted((w[3] for w in worst), reverse=True)
    assert worst[0][3] == pytest.approx(estimate.per_interval.max())
    k = int(np.argmax(estimate.per_interval))
    assert worst[0][:2] == (solution.t[k], solution.t[k + 1])
    # HS interpolates q and qd by separate cubics: a kinematic residual; Hermite's qd is q's derivative
    assert estimate.kinematic.max() > 1e-6
    assert dl.simulate_formulation(problem, "hermite", 21).error_estimate().kinematic.max() < 1e-10


def test_the_mean_residual_overstates_superconvergent_nodes():
    """Hermite's interpolant has a linear acceleration: |R| along it is second order while the nodes
    are fourth order, so the mean residual is not the estimate (the propagated local error is)."""
    problem = simulation_problem()
    residuals = [
        dl.simulate_formulation(problem, "hermite", nodes).error_estimate().relative_residual.max()
        for nodes in GRIDS[:3]
    ]
    assert np.all(np.abs(np.log2(np.array(residuals[:-1]) / residuals[1:]) - 2) < 0.5)
    estimated, _ = oscillator_run("hermite")
    # the estimate converges two orders faster than the mean residual
    gap = np.log2(estimated[:-1] / estimated[1:])[: len(residuals) - 1] - np.log2(
        np.array(residuals[:-1]) / residuals[1:]
    )
    assert np.all(gap > 1.5), gap


def test_estimate_uses_the_node_times_on_a_graded_grid():
    """On a non-uniform grid (t = T s^2): the exact trajectory as interpolant has a zero estimate; an
    interpolant that jumps at node k + 1 to the exact trajectory from another initial value is charged
    to interval k alone, and the propagated error after it is the difference of the two trajectories."""
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    t = problem.horizon * np.linspace(0.0, 1.0, 161) ** 2
    k, shift = 120, 1e-4

    def exact(times, start=q0):
        q, qd, qdd = oscillator_exact(np.atleast_1d(times), start, v0, **problem.model.parameters)
        return q[None], qd[None], qdd[None], None

    def solution_of(interpolant):
        q, qd, qdd, _ = interpolant(t)
        return SimpleNamespace(
            problem=problem, t=t, q=q, qd=qd, qdd=qdd, u=None, design_vector=np.zeros(0), interpolant=interpolant
        )

    assert estimate_error(solution_of(exact)).max() < 1e-9

    def jumping(times):
        times = np.atleast_1d(times)
        before, after = exact(times), exact(times, q0 + shift)
        late = times >= t[k + 1]
        return tuple(np.where(late, b, a) for a, b in zip(before[:3], after[:3])) + (None,)

    estimate = estimate_error(solution_of(jumping))
    assert int(np.argmax(estimate.local_error.max(axis=0))) == k
    assert np.delete(estimate.local_error, k, axis=1).max() < 1e-9
    difference = np.vstack(exact(t)[:2]) - np.vstack(exact(t, q0 + shift)[:2])
    assert np.max(np.abs(estimate.global_error[:, k + 1 :] - difference[:, k + 1 :])) < 1e-6 * shift
    assert np.max(np.abs(estimate.global_error[:, : k + 1])) < 1e-9


def test_plot_error_estimate_draws_steps_and_the_grid():
    import matplotlib

    matplotlib.use("Agg")
    from dynopt_lite.plotting import plot_error_estimate

    solution = dl.simulate_formulation(simulation_problem(), "tr", 21)
    figure = plot_error_estimate(solution)
    ax = figure.axes[0]
    assert ax.get_yscale() == "log"
    assert len(ax.patches) == 1 + solution.problem.model.n  # one staircase per drawn quantity
    assert "21 grid points" in ax.get_xlabel()
    with pytest.raises(TypeError, match="ErrorEstimate"):
        plot_error_estimate(solution, estimate="no")


def test_solution_without_interpolant_is_refused():
    solution = dl.simulate_formulation(simulation_problem(), "tr", 21)
    solution.interpolant = None
    with pytest.raises(ValueError, match="interpolant"):
        solution.error_estimate()


def test_conventional_estimate_tracks_its_re_simulation():
    """The conventional formulation has no closed form here: its true error at the nodes is measured
    against the tight-tolerance re-simulation of its optimal design (:meth:`Solution.verify`)."""
    from dynopt_lite.examples.oscillator import isolator_problem

    estimated, true = [], []
    for nodes in (41, 81):
        solution = dl.solve(isolator_problem(), "conventional", nodes, "casadi")
        assert solution.success, solution.message
        q, qd, _, _ = solution.verify().trajectory(solution.t)
        estimate = solution.error_estimate()
        estimated.append(estimate.max())
        true.append(_true_relative_error(solution, estimate, q, qd))
    # its time stepping is Newmark's average-acceleration method: Newmark's order
    _assert_tracks_at_order("conventional", np.array(estimated), np.array(true), formulation_entry("newmark").order)
