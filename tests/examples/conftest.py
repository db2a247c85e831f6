"""Fixtures shared by the tests of the worked examples.

A task's test module defines its ``problem`` fixture (the example's builder at its defaults), a
module-level ``NODES`` and ``SOLVED``, a mapping {formulation: formulation options or None}; the
fixtures below then give the example's own initial guess and one IPOPT solve per formulation of
``SOLVED`` on that grid, each computed once per module.
"""

import pytest

import dynopt_lite as dl
from dynopt_lite.examples import example_of


@pytest.fixture(scope="module")
def guess(problem):
    """The registered example's initial guess of ``problem`` (``Example.initial_guess``)."""
    return example_of(problem).initial_guess(problem)


@pytest.fixture(scope="module")
def solutions(request, problem, guess):
    """IPOPT at the module's ``NODES`` from ``guess``, for every formulation of its ``SOLVED``:
    {formulation: Solution}."""
    module = request.module
    return {
        name: dl.solve(problem, name, module.NODES, initial_guess=guess, formulation_options=options)
        for name, options in module.SOLVED.items()
    }
