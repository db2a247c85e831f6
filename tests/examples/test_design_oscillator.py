"""The isolator design problem solved by every formulation on both backends.

Tolerance: at 201 nodes (h = 0.02 s) the second-order formulations' optimal cost differs from the
grid-converged value by about 0.15 % (Richardson from 101 and 201 nodes), and the cost itself is
the maximum over the grid points of a smooth peak, an O(h^2) sampling error shared by all formulations.
So the formulations agree within 0.5 %, the backends on one formulation within 0.1 %, and the design
variables within 2 %.
"""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT, isolator_problem

NODES = 201
FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")


@pytest.fixture(scope="module")
def reference():
    solution = dl.solve(isolator_problem(), "hs", NODES, "casadi")
    assert solution.success
    return solution


@pytest.mark.parametrize("backend", ["casadi", "scipy"])
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_all_formulations_agree_on_the_optimum(formulation, backend, reference):
    solver = "slsqp" if (formulation == "conventional" and backend == "scipy") else None
    solution = dl.solve(isolator_problem(), formulation, NODES, backend, solver=solver)
    assert solution.success, solution.message
    assert abs(solution.cost / reference.cost - 1) < 5e-3
    for name in ("k", "c"):
        assert abs(solution.design[name] / reference.design[name] - 1) < 2e-2
    check = solution.verify()
    assert abs(check.peak / solution.cost - 1) < 1e-2
    assert check.max_violation["displacement"] < 1e-2 * ISOLATOR_DISPLACEMENT_LIMIT


@pytest.mark.parametrize("formulation", ["tr", "newmark"])
def test_backends_agree_closely(formulation):
    a = dl.solve(isolator_problem(), formulation, 101, "casadi")
    b = dl.solve(isolator_problem(), formulation, 101, "scipy")
    assert abs(a.cost / b.cost - 1) < 1e-3


def test_displacement_limit_is_active_at_the_optimum(reference):
    assert np.max(np.abs(reference.q[0])) == pytest.approx(ISOLATOR_DISPLACEMENT_LIMIT, rel=1e-6)


def test_sqpmethod_and_slsqp_reach_the_ipopt_optimum():
    ipopt = dl.solve(isolator_problem(), "tr", 51, "casadi")
    sqp = dl.solve(isolator_problem(), "tr", 51, "casadi", solver="sqpmethod")
    slsqp = dl.solve(isolator_problem(), "tr", 51, "scipy", solver="slsqp")
    for other in (sqp, slsqp):
        assert other.success, other.message
        assert abs(other.cost / ipopt.cost - 1) < 1e-5


def test_warm_start_from_another_formulation_and_grid_saves_iterations():
    coarse = dl.solve(isolator_problem(), "tr", 51, "casadi")
    cold = dl.solve(isolator_problem(), "hs", 101, "casadi")
    warm = dl.solve(isolator_problem(), "hs", 101, "casadi", initial_guess=coarse)
    assert warm.success and abs(warm.cost / cold.cost - 1) < 1e-6
    assert warm.stats["iterations"] < cold.stats["iterations"]


def test_interpolation_initial_guess_also_converges():
    solution = dl.solve(isolator_problem(), "cd", 101, "casadi", initial_guess="interpolation")
    assert solution.success
    assert abs(solution.cost / dl.solve(isolator_problem(), "cd", 101, "casadi").cost - 1) < 1e-5


def test_scaling_makes_the_scaled_jacobian_rows_unit_and_can_be_switched_off():
    from dynopt_lite.formulations import get_formulation
    from dynopt_lite.guesses import trajectory_source
    from dynopt_lite.nlp import NLP

    problem = isolator_problem()
    tr = get_formulation("tr")(problem, 51)
    source, design = trajectory_source(problem, "simulation")
    z0 = tr.initial_guess(source, design)
    scaled, plain = NLP(tr, z0, scaling=True), NLP(tr, z0, scaling=False)
    assert np.all(plain.s_z == 1) and np.all(plain.s_g == 1)
    J = scaled.numeric().constraint_jacobian(scaled.to_scaled(z0))
    row_max = np.asarray(abs(J).max(axis=1).todense()).ravel()
    np.testing.assert_allclose(row_max[row_max > 0], 1.0, rtol=1e-12)
    a = dl.solve(problem, "tr", 51, "scipy", scaling=True)
    b = dl.solve(problem, "tr", 51, "scipy", scaling=False)
    assert a.success
    assert a.stats["iterations"] != b.stats["iterations"] or abs(a.cost - b.cost) > 0
