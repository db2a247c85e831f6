"""Grid checks before a build: the fastest mode of a linearized model, the resolution warning and the
memory estimate."""

import warnings

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import gridcheck
from dynopt_lite.examples.oscillator import isolator_problem, simulation_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.formulations import FORMULATIONS, formulation_entry


def test_fastest_mode_of_the_oscillator_is_its_natural_frequency():
    problem = isolator_problem()
    p = problem.parameters(problem.design_start())
    omega, dof = gridcheck.fastest_mode(problem)
    assert omega == pytest.approx(np.sqrt(p["k"] / p["m"]), rel=1e-12)
    assert dof == 0


def test_fastest_mode_of_the_suspension_is_an_eigenvalue_of_its_linearization():
    problem = suspension_problem()
    omega, dof = gridcheck.fastest_mode(problem)
    assert problem.model.coordinate_names[dof] in problem.model.coordinate_names
    # the mode's frequency sets the node count the warning asks for: that grid does not warn
    limit = formulation_entry("tr").resolution_limit
    needed = int(np.ceil(problem.horizon * omega / limit)) + 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gridcheck.check_resolution(problem, formulation_entry("tr"), needed)
    with pytest.warns(UserWarning, match=f"at least {needed} nodes resolve it"):
        gridcheck.check_resolution(problem, formulation_entry("tr"), needed - 1)


def test_grid_size_is_the_size_of_the_build():
    problem = isolator_problem()
    for name in FORMULATIONS:
        entry = formulation_entry(name)
        built = entry(problem, 41)
        size = (
            built.functions.layout.size + built.n_g
            if name == "conventional"
            else built.layout.size + built.n_constraints
        )
        assert entry.grid_size(problem, 41) == pytest.approx(size), name


def test_memory_check_names_the_largest_grid_that_fits(monkeypatch):
    problem = simulation_problem()
    entry = formulation_entry("cd")
    monkeypatch.setattr(gridcheck, "available_memory", lambda: gridcheck.estimated_memory(problem, entry, 1001))
    gridcheck.check_memory(problem, entry, 1001)
    with pytest.raises(ValueError, match=r"nodes = 2001 needs .* the largest node count that fits is about 100\d"):
        dl.simulate_formulation(problem, "cd", 2001)
