"""Fixtures shared by the tests of the formulations."""

import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem


@pytest.fixture(scope="module")
def tr_optimum():
    """The isolator design by TR at 101 nodes on CasADi/IPOPT: the simultaneous optimum that the
    nested formulation reaches (test_conventional.py) and that Hermite and Spline agree with
    (test_hermite_spline.py)."""
    solution = dl.solve(isolator_problem(), "tr", nodes=101, backend="casadi")
    assert solution.success
    return solution
