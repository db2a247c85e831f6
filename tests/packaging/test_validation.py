"""Bad input gets a clear error naming the field and the allowed values; failed solves say why."""

import math

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem, simulation_problem
from dynopt_lite.models import Oscillator


def test_unknown_names_list_the_allowed_ones():
    problem = isolator_problem()
    with pytest.raises(ValueError, match="formulation must be one of .*'hs'"):
        dl.solve(problem, "rk4")
    with pytest.raises(ValueError, match="backend must be one of .*'scipy'"):
        dl.solve(problem, "tr", backend="matlab")
    with pytest.raises(ValueError, match="solver for backend 'casadi' must be one of .*'ipopt'"):
        dl.solve(problem, "tr", backend="casadi", solver="snopt")
    with pytest.raises(ValueError, match="initial_guess must be one of"):
        dl.solve(problem, "tr", initial_guess="random")
    with pytest.raises(ValueError, match="accelerations must be one of"):
        dl.solve(problem, "tr", formulation_options={"accelerations": "implicit"})


@pytest.mark.parametrize("nodes", [0, 1, 2, -5])
def test_too_few_nodes(nodes):
    with pytest.raises(ValueError, match="nodes must be >= 3"):
        dl.solve(isolator_problem(), "tr", nodes=nodes)


def test_nodes_must_be_an_integer():
    with pytest.raises(TypeError, match="nodes must be an integer"):
        dl.solve(isolator_problem(), "cd", nodes=10.5)


def test_lower_bound_above_upper_bound():
    with pytest.raises(ValueError, match="design variable k: lower bound 5.0 is above upper bound 1.0"):
        dl.DesignVariable("k", 5.0, 1.0, 2.0)
    with pytest.raises(ValueError, match="constraint displacement: lower bound"):
        isolator_problem().replace(path_constraints=[dl.PathConstraint("displacement", lambda r: r.q[0], 1.0, -1.0)])


def test_start_outside_bounds_and_unknown_design_name():
    with pytest.raises(ValueError, match="outside its bounds"):
        dl.DesignVariable("k", 1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="not a parameter of model 'oscillator'; allowed: m, c, k"):
        isolator_problem().replace(design=[dl.DesignVariable("spring", 1.0, 2.0, 1.5)])


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_or_infinite_parameters(value):
    with pytest.raises(ValueError, match="must be finite"):
        Oscillator(stiffness=value)
    with pytest.raises(ValueError, match="horizon T must be finite"):
        simulation_problem(horizon=value)


def test_nonpositive_mass_and_horizon():
    with pytest.raises(ValueError, match="mass.* must be > 0"):
        Oscillator(mass=0.0)
    with pytest.raises(ValueError, match="horizon T must be > 0"):
        simulation_problem(horizon=-1.0)


def test_wrong_array_shapes():
    with pytest.raises(ValueError, match=r"initial_state q0 must have shape \(1,\); got shape \(2,\)"):
        dl.Problem(Oscillator(), 1.0, initial_state=([0.0, 1.0], [0.0]))
    with pytest.raises(ValueError, match="initial_state qd0 contains NaN"):
        dl.Problem(Oscillator(), 1.0, initial_state=([0.0], [np.nan]))


def test_type_errors_name_the_field():
    with pytest.raises(TypeError, match="problem must be a dynopt_lite Problem"):
        dl.solve("suspension")
    with pytest.raises(TypeError, match="model must be a dynopt_lite Model"):
        dl.Problem("oscillator", 1.0)
    with pytest.raises(TypeError, match="scaling must be True or False"):
        dl.solve(isolator_problem(), "tr", scaling="yes")


def test_infeasible_problem_reports_the_violated_group():
    problem = isolator_problem(displacement_limit=1e-3)
    solution = dl.solve(problem, "tr", 51, "casadi")
    assert not solution.success
    assert "displacement" in solution.message
    worst = {name: (amount, time) for name, amount, time in solution.worst_violations(3)}
    assert "displacement" in worst
    amount, time = worst["displacement"]
    assert amount > 1e-3 and 0.0 <= time <= problem.horizon


def test_iteration_limit_is_reported():
    solution = dl.solve(isolator_problem(), "tr", 51, "casadi", **{"ipopt.max_iter": 2})
    assert not solution.success
    assert solution.status == "Maximum_Iterations_Exceeded"
    solution = dl.solve(isolator_problem(), "tr", 51, "scipy", maxiter=3)
    assert not solution.success and solution.status == "iteration_limit"


def test_bad_solver_option_is_a_clear_error():
    with pytest.raises(ValueError, match="CasADi rejected the options for ipopt"):
        dl.solve(isolator_problem(), "tr", 21, "casadi", no_such_option=1)
