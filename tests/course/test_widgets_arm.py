"""The lifting-arm panel without a browser: setting a slider's value re-solves the lift."""

import pytest

import dynopt_lite as dl
from dynopt_lite.examples.arm import TARGET, initial_guess, lifting_problem
from dynopt_lite.widgets import arm as widgets_arm

#: a coarse grid keeps the test quick; TR with acceleration variables converges there from the guess
NODES = 11
OPTIONS = {"accelerations": "variables"}


@pytest.fixture(scope="module")
def start():
    problem = lifting_problem()
    solution = dl.solve(problem, "tr", NODES, initial_guess=initial_guess(problem), formulation_options=OPTIONS)
    assert solution.success, solution.message
    return solution


def test_panel_from_a_start_shows_it_without_solving(start):
    panel = widgets_arm.arm_lift_panel(start, verify=False)
    assert panel.error is None and panel.result is start and not panel.warm_started
    assert (panel.load_mass.value, panel.duration.value) == (2.0, 1.0)
    assert panel.target == pytest.approx(TARGET)
    controls = (panel.load_mass, panel.duration, panel.target_x, panel.target_y, panel.target_z)
    assert {c.continuous_update for c in controls} == {False}
    assert panel.figure is not None and len(panel.figure.axes) == 2
    assert "effort" in panel.status.value


def test_heavier_load_resolves_with_warm_start(start):
    panel = widgets_arm.arm_lift_panel(start)
    first = panel.result
    panel.load_mass.value = 4.0
    heavier = panel.result
    assert panel.error is None, panel.error
    assert heavier is not first and heavier.success and panel.warm_started
    assert heavier.problem.model.parameters["load_mass"] == 4.0
    assert heavier.cost > 1.5 * first.cost  # measured 0.0750 against 0.0385
    assert panel.resimulation["grip_distance"] < 0.01
    assert "warm start" in panel.status.value


def test_panel_rejects_bad_input(start):
    with pytest.raises(TypeError, match="start"):
        widgets_arm.arm_lift_panel("not a solution")
    with pytest.raises(ValueError, match="duration"):
        widgets_arm.arm_lift_panel(start, duration=5.0)
