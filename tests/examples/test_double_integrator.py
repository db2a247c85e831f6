"""The rest-to-rest double integrator: every simultaneous formulation converges to the exact optimum
J* = 12 / T^3 at its order, and its multipliers to the costate."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.double_integrator import double_integrator_problem, exact_solution, optimal_cost

SECOND_ORDER = ("tr", "cd", "newmark", "spline")
#: the optimum is a cubic x(t) with a linear u(t): inside the spaces of HS and Hermite, which are exact
EXACT = ("hs", "hermite")


def _errors(formulation, nodes, horizon=2.0):
    problem = double_integrator_problem(horizon)
    solution = dl.solve(problem, formulation, nodes, "casadi")
    assert solution.success, solution.message
    exact = exact_solution(solution.t, horizon)
    return abs(solution.cost - exact["J"]), np.max(np.abs(solution.q[0] - exact["x"])), solution


def test_exact_solution_satisfies_the_problem():
    t = np.linspace(0, 2.0, 2001)
    exact = exact_solution(t, 2.0)
    assert (exact["x"][0], exact["xd"][0], exact["x"][-1], exact["xd"][-1]) == pytest.approx((0, 0, 1, 0), abs=1e-14)
    assert np.allclose(np.gradient(exact["xd"], t, edge_order=2), exact["u"], atol=1e-9)
    assert np.trapezoid(exact["u"] ** 2, t) == pytest.approx(optimal_cost(2.0), rel=1e-6)
    assert optimal_cost(2.0) == 12 / 8


@pytest.mark.parametrize("formulation", SECOND_ORDER)
def test_second_order_formulations_converge_at_order_two(formulation):
    (cost_a, state_a, _), (cost_b, state_b, _) = (_errors(formulation, nodes) for nodes in (21, 41))
    assert 1.8 < np.log2(cost_a / cost_b) < 2.2
    assert 1.8 < np.log2(state_a / state_b) < 2.2


@pytest.mark.parametrize("formulation", EXACT)
def test_hs_and_hermite_are_exact_on_the_cubic_optimum(formulation):
    cost_error, state_error, solution = _errors(formulation, 11)
    assert cost_error < 1e-10 * optimal_cost(2.0) and state_error < 1e-10
    assert np.max(np.abs(solution.u[0] - exact_solution(solution.t, 2.0)["u"])) < 1e-9


@pytest.mark.parametrize("formulation", ("cd", "newmark", "spline"))
def test_equation_of_motion_multipliers_are_the_weighted_costate(formulation):
    """Stationarity in u_j: mu_j = w_j 2 u_j exactly, with w_j the trapezoid weights of the cost at the
    nodes, so mu_j / w_j approximates p_v = 2 u* as the discrete control approximates u* (slowest at
    the two end nodes: a few per cent of max |p_v| at 41 nodes)."""
    _, _, solution = _errors(formulation, 41)
    h = solution.t[1] - solution.t[0]
    weights = np.full(solution.nodes, h)
    weights[[0, -1]] = h / 2
    density = solution.multipliers["eom"] / weights
    assert np.max(np.abs(density - 2 * solution.u[0])) < 1e-6 * np.max(np.abs(density))
    p_v = exact_solution(solution.t, 2.0)["p_v"]
    assert np.max(np.abs(density - p_v)) < 3e-2 * np.max(np.abs(p_v))
