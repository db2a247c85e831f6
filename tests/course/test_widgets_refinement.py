"""The refinement panel of lesson 14 without a browser: moving the tolerance refines with dl.refine."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.widgets.refinement import refinement_panel, response_of


@pytest.fixture(scope="module")
def start():
    return dl.solve(isolator_problem(), "tr", 21)


def test_a_tighter_tolerance_refines_to_more_points_and_meets_it(start):
    panel = refinement_panel(start, tolerance=1e-2)
    assert panel.error is None, panel.error
    assert panel.tolerance.continuous_update is False
    loose = panel.result
    panel.tolerance.value = 1e-3
    tight = panel.result
    assert panel.error is None, panel.error
    assert tight is not loose and tight.nodes > loose.nodes
    assert tight.refinement.converged and tight.refinement.rounds[-1].max_estimate <= 1e-3
    assert "refinement" in panel.status.value and panel.figure is not None


def test_the_response_drawn_is_the_peak_costs_response(start):
    times = np.asarray(start.t)
    assert np.max(np.abs(response_of(start, times))) == pytest.approx(start.cost, rel=1e-6)


def test_the_panel_takes_a_solution_only():
    with pytest.raises(TypeError, match="start must be a dynopt_lite Solution"):
        refinement_panel("tr")
