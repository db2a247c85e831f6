"""The suspension panel without a browser: setting a slider's value re-solves the design."""

import pytest

from dynopt_lite.examples.suspension import group_limits
from dynopt_lite.widgets import suspension as widgets_suspension


def test_moving_the_bump_height_resolves():
    panel = widgets_suspension.suspension_panel("cd", 101)
    first = panel.result
    assert panel.error is None, panel.error
    assert first.success, first.message
    assert panel.height.continuous_update is False
    panel.height.value = 0.03
    lower = panel.result
    assert panel.error is None, panel.error
    assert lower is not first and lower.success
    assert lower.cost < first.cost  # a lower bump: a smaller peak seat acceleration
    assert len(panel._resolvers) == 1  # the NLP was not rebuilt
    assert "peak seat acceleration" in panel.status.value


def test_the_panel_shows_the_resimulation_and_the_usage_of_each_limit():
    panel = widgets_suspension.suspension_panel("cd", 101)
    assert panel.error is None, panel.error
    assert panel.verification is panel.result.verify()
    assert set(panel.usage) == set(group_limits(panel.result.problem))
    assert max(panel.usage.values()) == pytest.approx(1.0, abs=0.05)  # some limit is active
    travel = panel.usage["seat_travel"]
    panel.seat_travel.value = 0.02  # the same motion, twice the limit
    assert panel.usage["seat_travel"] == pytest.approx(travel / 2, rel=0.05)
    assert "verify(): true peak" in panel.status.value and "/ limit" in panel.status.value
    assert len(panel.figure.axes) == 2
