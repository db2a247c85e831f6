"""The re-simulation's budget of right-hand-side evaluations: a runaway replay ends with an error
that says where it stopped (dynopt_lite.simulation.dop853), in seconds instead of hours."""

import math

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import simulation
from dynopt_lite.examples.arm import lifting_problem, resimulate_windows
from dynopt_lite.examples.oscillator import isolator_problem


def test_finite_time_blow_up_is_abandoned_at_the_budget():
    """y' = y^2, y(0) = 1 reaches infinity at t = 1: the integrator stops near it, within budget."""
    calls = []

    def rhs(t, y):
        calls.append(t)
        return y**2

    with pytest.raises(simulation.ReplayDiverged, match="gave up at t = ") as caught:
        simulation.dop853(rhs, (0.0, 2.0), np.array([1.0]), 1e-10, 1e-12, budget=5000)
    assert len(calls) == 5000
    assert 0.99 < caught.value.t < 1.0 and caught.value.span == (0.0, 2.0)


def test_a_normal_replay_is_not_affected():
    """The isolator's replay needs a few thousand evaluations: the default budget is far above it."""
    solution = dl.solve(isolator_problem(), "hs", 21)
    assert solution.verify().verified


def test_verify_names_the_runaway(monkeypatch):
    """With a budget too small for the replay, verify() raises ReplayDiverged (a RuntimeError)."""
    solution = dl.solve(isolator_problem(), "tr", 21)
    monkeypatch.setattr(simulation, "REPLAY_BUDGET", 50)
    with pytest.raises(RuntimeError, match="runs away"):
        solution.verify(window=math.inf)


@pytest.mark.slow
def test_arm_windows_report_a_runaway_as_an_unmet_task(monkeypatch):
    """resimulate_windows does not raise: a window that runs away leaves the grip unreached (inf)."""
    solution = dl.solve(lifting_problem(), "tr", 11)
    assert resimulate_windows(solution, windows=10)["diverged"] == ""
    monkeypatch.setattr(simulation, "REPLAY_BUDGET", 30)
    check = resimulate_windows(solution, windows=10)
    assert "gave up" in check["diverged"]
    assert check["grip_distance"] == math.inf and check["state_defect"] == math.inf
