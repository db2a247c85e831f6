"""Widget wiring without a browser: setting a widget's value runs the panel's callback."""

import dataclasses
import importlib

import pytest

from dynopt_lite import course
from dynopt_lite.examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT
from dynopt_lite.widgets import base, oscillator


def test_grid_returns_the_fast_value_only_under_the_flag(monkeypatch):
    monkeypatch.setattr(course, "FAST", False)
    assert course.grid((51, 101, 201), (101,)) == (51, 101, 201)
    monkeypatch.setattr(course, "FAST", True)
    assert course.grid((51, 101, 201), (101,)) == (101,)


def test_fast_flag_is_read_from_the_environment(monkeypatch):
    for value, expected in (("1", True), ("0", False), ("", False)):
        monkeypatch.setenv("DYNOPT_LITE_FAST", value)
        assert importlib.reload(course).FAST is expected
    monkeypatch.delenv("DYNOPT_LITE_FAST")
    assert importlib.reload(course).FAST is False


def test_oscillator_explorer_resimulates_when_a_slider_moves():
    panel = oscillator.oscillator_explorer()
    assert panel.error is None
    assert {panel.k.continuous_update, panel.c.continuous_update} == {False}
    assert panel.result.displacement_limit == ISOLATOR_DISPLACEMENT_LIMIT
    first = panel.result
    panel.k.value = 5.0
    assert panel.result is not first and panel.result.design["k"] == 5.0
    assert panel.result.peak > first.peak  # a stiffer spring passes more force to the base
    panel.c.value = 0.1
    panel.k.value = 0.2  # soft and lightly damped: the mass moves beyond the limit
    assert not panel.result.feasible and panel.result.violations["displacement"] > 0
    assert panel.figure is not None and len(panel.figure.axes) == 2


def test_isolator_resolver_resolves_with_warm_start_when_the_limit_changes():
    panel = oscillator.isolator_resolver(nodes=51)
    assert panel.error is None and panel.result.success
    assert not panel.warm_started
    assert {panel.limit.continuous_update, panel.nodes.continuous_update} == {False}
    first = panel.result
    panel.limit.value = 0.4
    second = panel.result
    assert second is not first and second.success and panel.warm_started
    assert abs(second.design["k"] - first.design["k"]) > 1e-3
    assert second.cost > first.cost  # a tighter limit costs force
    assert panel.verification is second.verify()
    assert panel.verification.max_violation["displacement"] < 1e-2 * 0.4
    tradeoff = panel.tradeoff[("tr", 51)]
    assert tradeoff == {ISOLATOR_DISPLACEMENT_LIMIT: first.cost, 0.4: second.cost}  # the curve collects
    assert len(panel.figure.axes) == 3


def test_isolator_resolver_follows_the_formulation_and_nodes():
    panel = oscillator.isolator_resolver(nodes=51)
    panel.formulation.value = "hs"
    assert panel.result.formulation == "hs" and panel.result.success
    panel.nodes.value = 61
    assert panel.result.nodes == 61 and panel.result.success


def test_progress_bar_is_a_callback():
    progress = base.progress_bar("sweep", display=False)
    progress(3, 10, "101 nodes")
    assert (progress.bar.value, progress.bar.max) == (3, 10)
    assert "101 nodes" in progress.label.value
    progress(10, 10)
    assert progress.bar.bar_style == "success"
    with pytest.raises(ValueError, match="done"):
        progress(-1, 10)
    assert list(base.track([1, 2], display=False)) == [1, 2]


def test_progress_bar_follows_a_comparison():
    """compare()'s progress events drive the bar: a SolveStarted begins item i, its SolveFinished ends it."""
    from dynopt_lite.compare import compare
    from dynopt_lite.examples.oscillator import isolator_problem

    bar = base.progress_bar("comparison", display=False)
    seen = []

    def spy(message):
        bar.report(message)
        seen.append(bar.bar.value)

    rows = compare(isolator_problem(), nodes=21, formulations="tr,cd", backends="casadi", progress=spy)
    assert [row["formulation"] for row in rows] == ["tr", "cd"]
    assert seen == [0, 1, 1, 2] and bar.bar.max == 2
    assert bar.bar.bar_style == "success" and "cd on casadi" in bar.label.value
    bar.report("writing figures")
    assert bar.label.value == "writing figures" and bar.bar.value == 2


def test_warm_start_falls_back_to_the_cold_guess_and_keeps_successes_only():
    from dynopt_lite.examples.oscillator import isolator_problem
    from dynopt_lite.guesses import time_scaled_guess

    sequence = base.WarmStart("tr", 21)
    first, warm = sequence.solve(isolator_problem(), "simulation")
    assert first.success and not warm and sequence.last_success is first  # nothing to start from yet
    longer, warm = sequence.solve(isolator_problem(horizon=5.0), "simulation")
    assert longer.success and warm and sequence.last_success is longer  # from the stretched optimum
    failed = dataclasses.replace(longer, success=False)
    sequence.remember(failed)
    assert sequence.last_success is longer  # a failure is not a start
    guess = time_scaled_guess(longer, isolator_problem(horizon=2.5))
    q, qd, _, _ = guess([1.25])
    q_long, qd_long, _, _ = longer.interpolant([2.5])
    assert q == pytest.approx(q_long) and qd == pytest.approx(2.0 * qd_long)
    with pytest.raises(TypeError, match="solution"):
        time_scaled_guess("not a solution", isolator_problem())
