"""The panels of the method lessons (02-06, 10) without a browser: setting a control's value recomputes."""

import numpy as np
import pytest

from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.stability import amplification
from dynopt_lite.widgets import methods, solving


def test_fd_step_panel_shows_truncation_and_round_off():
    panel = methods.fd_step_panel(nodes=51, sweep=())
    assert panel.error is None and panel.step.continuous_update is False
    middle = panel.result
    assert middle.step == pytest.approx(1e-6) and middle.error < 1e-7
    assert middle.simulations == 1 + 2 * 2  # z = (k, c, beta): beta never enters the response
    panel.step.value = 1e-12
    small = panel.result
    assert small is not middle and small.error > 100 * middle.error  # round-off: error grows like 1/delta
    assert "round-off" in panel.status.value
    panel.step.value = 1e-1
    large = panel.result
    assert large.error > 100 * middle.error  # truncation: error grows like delta^2
    assert "truncation" in panel.status.value
    assert set(panel.curve) == {middle.step, small.step, large.step}
    assert panel.figure is not None and len(panel.figure.axes) == 1


def test_transcription_panel_redraws_the_pattern_and_the_error():
    panel = methods.transcription_panel(("tr", "hs"), nodes=21)
    assert panel.error is None and panel.nodes.continuous_update is False
    coarse = panel.result
    N = coarse.nodes - 1
    assert coarse.pattern.shape == (2 * (N + 1), 2 * (N + 1))  # simulation mode: a square system
    assert coarse.nonzeros == 8 * N + 2  # lesson 04's count for TR
    panel.nodes.value = 41
    fine = panel.result
    assert fine.nonzeros == 8 * 40 + 2
    assert fine.max_error < coarse.max_error / 3  # second order: about 4x smaller
    panel.formulation.value = "hs"
    hs = panel.result
    assert hs.formulation == "hs" and hs.nodes == 41
    assert hs.nonzeros != fine.nonzeros and hs.max_error < 0.1 * fine.max_error
    assert panel.history == {"tr": {21: coarse.max_error, 41: fine.max_error}, "hs": {41: hs.max_error}}
    row_names = [name for name, _, _ in hs.blocks[0]]
    assert "initial_state" in row_names
    assert len(panel.figure.axes) == 3


def test_transcription_panel_rejects_bad_input():
    with pytest.raises(ValueError, match="formulation"):
        methods.transcription_panel(("tr", "conventional"))
    with pytest.raises(ValueError, match="design"):
        methods.transcription_panel(problem=isolator_problem())


def test_amplification_of_cd_is_its_characteristic_root():
    """CD on qdd = -omega^2 q: q_{k+1} - (2 - (omega h)^2) q_k + q_{k-1} = 0, roots of l^2 - (2 - x^2) l + 1."""
    for omega_h in (0.5, 1.5, 2.5, 3.0):
        roots = np.roots([1.0, -(2.0 - omega_h**2), 1.0])
        assert amplification("cd", omega_h) == pytest.approx(np.max(np.abs(roots)), rel=1e-9)
    assert amplification("tr", 3.0) == pytest.approx(1.0, abs=1e-9)  # average acceleration: no growth
    with pytest.raises(ValueError, match="omega_h"):
        amplification("cd", 0.0)


def test_stability_panel_marks_cd_beyond_omega_h_2():
    panel = methods.stability_panel(("tr", "cd", "spline"), omega_h=1.9)
    assert panel.error is None and panel.omega_h.continuous_update is False
    assert panel.result.unstable == []
    panel.omega_h.value = 2.1
    result = panel.result
    assert result.unstable == ["cd"] and result.amplification["cd"] > 1.5
    response = result.responses["cd"]
    assert np.max(np.abs(response.q[0])) > 100  # the free vibration grows step by step
    panel.omega_h.value = 3.8  # beyond Spline's limit 2 sqrt(3)
    assert set(panel.result.unstable) == {"cd", "spline"}
    assert set(panel.history["cd"]) == {1.9, 2.1, 3.8}
    assert "unstable" in panel.status.value and len(panel.figure.axes) == 3
    with pytest.raises(ValueError, match="omega_h"):
        methods.stability_panel(omega_h=10.0)


def test_scaling_panel_changes_the_path_not_the_optimum():
    panel = solving.scaling_panel(isolator_problem(), "tr", 21)
    assert panel.error is None and panel.result.success
    scaled = panel.result
    panel.scaling.value = False
    unscaled = panel.result
    assert unscaled is not scaled and unscaled.success
    assert set(panel.runs) == {("ipopt", True), ("ipopt", False)}
    assert unscaled.cost == pytest.approx(scaled.cost, rel=1e-6)
    panel.scaling.value = True
    assert panel.result is scaled  # a pair already run is shown, not solved again
    assert "largest relative difference" in panel.status.value
    with pytest.raises(ValueError, match="solver"):
        solving.scaling_panel(isolator_problem(), solver="newton")


def test_formulation_panel_collects_work_and_precision():
    panel = solving.formulation_panel(isolator_problem(), nodes=26, node_choices=(26, 51))
    assert panel.error is None
    tr_coarse = panel.result
    assert tr_coarse.solution.success and tr_coarse.peak_error is not None
    panel.nodes.value = 51
    tr_fine = panel.result
    assert tr_fine.solution.nodes == 51 and tr_fine.peak_error < tr_coarse.peak_error
    panel.formulation.value = "hs"
    hs = panel.result
    assert hs.solution.formulation == "hs" and hs.peak_error < tr_fine.peak_error  # fourth order
    assert set(panel.runs) == {("tr", 26), ("tr", 51), ("hs", 51)}
    assert "Jacobian nonzeros" in panel.status.value and len(panel.figure.axes) == 2
    with pytest.raises(ValueError, match="formulation"):
        solving.formulation_panel(isolator_problem(), formulations=("tr", "euler"))
