"""Property-based tests: the public entry points raise only the documented exceptions
(ValueError, TypeError) for any input, and never a bare error from deep inside NumPy or CasADi."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.models import Oscillator

DOCUMENTED = (ValueError, TypeError)
anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=3),
)
numbers = st.floats(allow_nan=True, allow_infinity=True, width=64)
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(name=anything, lower=numbers, upper=numbers, start=anything)
def test_design_variable(name, lower, upper, start):
    try:
        d = dl.DesignVariable(str(name), lower, upper, start)
    except DOCUMENTED:
        return
    assert d.lower <= d.start <= d.upper and math.isfinite(d.start)


@FAST
@given(mass=anything, damping=anything, stiffness=anything)
def test_oscillator_parameters(mass, damping, stiffness):
    try:
        m = Oscillator(mass=mass, damping=damping, stiffness=stiffness)
    except DOCUMENTED:
        return
    assert m.parameters["m"] > 0 and m.parameters["k"] >= 0


@FAST
@given(horizon=anything, q0=anything, v0=anything)
def test_problem_construction(horizon, q0, v0):
    try:
        problem = dl.Problem(Oscillator(), horizon, initial_state=(q0, v0))
    except DOCUMENTED:
        return
    assert problem.horizon > 0 and np.all(np.isfinite(problem.initial_state[0]))


@settings(max_examples=40, deadline=None)
@given(
    formulation=st.one_of(st.sampled_from(dl.FORMULATIONS), anything),
    backend=st.one_of(st.sampled_from(list(dl.SOLVERS)), anything),
    solver=st.one_of(st.none(), st.sampled_from(["ipopt", "slsqp", "sqpmethod", "trust-constr"]), anything),
    nodes=st.one_of(st.integers(-3, 4), anything),
)
def test_solve_arguments(formulation, backend, solver, nodes):
    """Only tiny grids are drawn (nodes <= 4) so that accepted combinations solve in milliseconds."""
    try:
        solution = dl.solve(
            isolator_problem(),
            formulation,
            nodes,
            backend,
            solver=solver,
            **({"maxiter": 5} if backend == "scipy" else {}),
        )
    except DOCUMENTED:
        return
    assert isinstance(solution, dl.Solution)
    assert isinstance(solution.status, str) and isinstance(solution.success, bool)
