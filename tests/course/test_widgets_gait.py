"""The walking-step panel without a browser: setting a slider's value re-solves the step."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.gait import initial_guess, step_problem
from dynopt_lite.guesses import time_scaled_guess
from dynopt_lite.widgets import gait as widgets_gait

#: a coarse grid keeps the test quick; HS with acceleration variables converges there from the guess
NODES = 31
OPTIONS = {"accelerations": "variables"}


@pytest.fixture(scope="module")
def start():
    problem = step_problem()
    solution = dl.solve(problem, "hs", NODES, initial_guess=initial_guess(problem), formulation_options=OPTIONS)
    assert solution.success, solution.message
    return solution


def test_time_scaled_guess_is_the_same_motion_at_another_pace(start):
    faster = step_problem(0.6, 1.5)  # T = 0.4 s instead of 0.5 s
    guess = time_scaled_guess(start, faster)
    t = np.linspace(0.0, faster.horizon, 9)
    q, qd, qdd, u = guess(t)
    q0, qd0, qdd0, u0 = start(t * 1.25)
    np.testing.assert_allclose(q, q0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(qd, 1.25 * qd0, rtol=1e-14)
    np.testing.assert_allclose(qdd, 1.25**2 * qdd0, rtol=1e-14)
    np.testing.assert_allclose(u, u0, rtol=0, atol=1e-12)
    assert widgets_gait.step_of(start) == (0.6, 1.2)


def test_panel_from_a_start_shows_it_without_solving(start):
    panel = widgets_gait.gait_step_panel(start, verify=False)
    assert panel.error is None and panel.result is start and not panel.warm_started
    assert (panel.speed.value, panel.step_length.value) == (1.2, 0.6)
    assert {panel.speed.continuous_update, panel.step_length.continuous_update} == {False}
    assert panel.resimulation is None and panel.admissibility["admissible"]
    assert panel.figure is not None and len(panel.figure.axes) == 2
    assert "cost" in panel.status.value


@pytest.mark.slow
def test_moving_a_slider_resolves_with_warm_start(start):
    panel = widgets_gait.gait_step_panel(start)
    first = panel.result
    panel.speed.value = 1.4
    faster = panel.result
    assert panel.error is None, panel.error
    assert faster is not first and faster.success and panel.warm_started
    assert faster.problem.horizon == pytest.approx(0.6 / 1.4)
    assert faster.cost > 1.2 * first.cost  # walking faster costs more torque
    assert panel.resimulation["landing_distance"] < 0.05  # measured 4 mm (8.7 cm at 1.2 m/s on this grid)
    assert "warm start" in panel.status.value
    panel.step_length.value = 0.5
    shorter = panel.result
    assert shorter is not faster and shorter.success and panel.warm_started
    assert widgets_gait.step_of(shorter) == (0.5, 1.4)
    assert shorter.cost < faster.cost  # shorter steps at the same speed: less torque


def test_panel_rejects_bad_input(start):
    with pytest.raises(TypeError, match="start"):
        widgets_gait.gait_step_panel("not a solution")
    with pytest.raises(ValueError, match="speed"):
        widgets_gait.gait_step_panel(start, speed=5.0)
