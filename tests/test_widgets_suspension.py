"""The suspension panel without a browser: setting a slider's value re-solves the design."""
import matplotlib

matplotlib.use("Agg")

from dynopt_lite.widgets import suspension as widgets_suspension  # noqa: E402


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
    assert lower.cost < first.cost            # a lower bump: a smaller peak seat acceleration
    assert len(panel._resolvers) == 1         # the NLP was not rebuilt
    assert "peak seat acceleration" in panel.status.value
