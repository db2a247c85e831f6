"""Observed orders of accuracy in simulation mode against the oscillator's closed form."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import simulation_problem
from dynopt_lite.models import oscillator_exact

GRIDS = (51, 101, 201, 401)
# expected order of the displacement error at the grid points (theory: TR, CD, Newmark 2; HS 4)
EXPECTED = {"tr": 2, "cd": 2, "newmark": 2, "hs": 4}


def observed_orders(formulation, **options):
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for nodes in GRIDS:
        solution = dl.simulate_formulation(problem, formulation, nodes, **options)
        assert solution.success, solution.message
        exact, _, _ = oscillator_exact(solution.t, q0, v0, **problem.model.parameters)
        errors.append(np.max(np.abs(solution.q[0] - exact)))
    errors = np.array(errors)
    return np.log2(errors[:-1] / errors[1:]), errors


@pytest.mark.parametrize("formulation", sorted(EXPECTED))
def test_observed_order_matches_theory(formulation):
    orders, errors = observed_orders(formulation)
    assert abs(orders[-1] - EXPECTED[formulation]) < 0.1, (orders, errors)
    assert np.all(np.diff(errors) < 0)


def test_hs_with_acceleration_variables_is_the_same_method():
    problem = simulation_problem()
    a = dl.simulate_formulation(problem, "hs", 101)
    b = dl.simulate_formulation(problem, "hs", 101, accelerations="variables")
    assert np.max(np.abs(a.q - b.q)) < 1e-12


def test_tr_with_accelerations_as_variables_equals_newmark_average_acceleration():
    problem = simulation_problem()
    newmark = dl.simulate_formulation(problem, "newmark", 101, beta=0.25, gamma=0.5)
    tr_variables = dl.simulate_formulation(problem, "tr", 101, accelerations="variables")
    tr_eliminated = dl.simulate_formulation(problem, "tr", 101)
    for other in (tr_variables, tr_eliminated):
        assert np.max(np.abs(newmark.q - other.q)) < 1e-13
        assert np.max(np.abs(newmark.qd - other.qd)) < 1e-13
        assert np.max(np.abs(newmark.qdd - other.qdd)) < 1e-12


def test_newmark_with_gamma_not_half_is_first_order():
    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for nodes in (201, 401):
        s = dl.simulate_formulation(problem, "newmark", nodes, beta=0.3025, gamma=0.6)
        exact, _, _ = oscillator_exact(s.t, q0, v0, **problem.model.parameters)
        errors.append(np.max(np.abs(s.q[0] - exact)))
    assert abs(np.log2(errors[0] / errors[1]) - 1) < 0.15
