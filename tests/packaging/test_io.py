"""Saved solutions and tables load back unchanged (bit for bit)."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.io import load_solution, load_table, save_solution, save_table


def test_solution_round_trip_is_bit_for_bit(tmp_path):
    problem = isolator_problem()
    solution = dl.solve(problem, "hs", 41, "casadi")
    path = save_solution(solution, tmp_path / "isolator")
    loaded = load_solution(path, problem)
    for key in ("t", "q", "qd", "qdd", "z"):
        assert np.array_equal(getattr(loaded, key), getattr(solution, key))
    for key in ("design", "cost", "status", "success", "stats", "violations", "formulation_options", "history"):
        assert getattr(loaded, key) == getattr(solution, key)
    assert len(loaded.history) == solution.stats["iterations"] + 1
    assert list(loaded.multipliers) == list(solution.multipliers) and "displacement" in loaded.multipliers
    for name, values in solution.multipliers.items():
        assert np.array_equal(loaded.multipliers[name], values) and loaded.multipliers[name].dtype == values.dtype
    t = np.linspace(0, problem.horizon, 333)
    for a, b in zip(loaded(t)[:3], solution(t)[:3]):
        assert np.array_equal(a, b)
    assert loaded.verify().peak == solution.verify().peak


def test_scipy_history_round_trip(tmp_path):
    """trust-constr's history (other keys than IPOPT's) and multipliers load back bit for bit."""
    problem = isolator_problem()
    solution = dl.solve(problem, "hs", 21, "scipy", solver="trust-constr")
    loaded = load_solution(save_solution(solution, tmp_path / "tc"), problem)
    assert loaded.history == solution.history and "trust_radius" in loaded.history[-1]
    assert all(np.array_equal(loaded.multipliers[k], v) for k, v in solution.multipliers.items())


def test_table_round_trip(tmp_path):
    rows = [{"formulation": "tr", "cost": 0.1 + 0.2, "design": {"k": 1 / 3}, "success": True}]
    assert load_table(save_table(rows, tmp_path / "t.json")) == rows


def test_bad_files_are_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_solution(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(2))
    with pytest.raises(ValueError, match="not a dynopt_lite solution file"):
        load_solution(bad)
    (tmp_path / "bad.json").write_text("{nope")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_table(tmp_path / "bad.json")


def test_check_design_and_transcription_helpers():
    problem = isolator_problem()
    start = dl.check_design(problem)
    assert start.peak > 0 and set(start.max_violation) >= {"displacement", "peak_force"}
    transcription = dl.transcribe(problem, "tr", 21)
    z = np.linspace(0.1, 1.0, transcription.layout.size)
    values = transcription.constraint_values(z)
    assert values["peak_force"].shape == (21, 2) and values["displacement"].shape == (21, 1)
    J = transcription.jacobian(z)
    assert J.shape == (transcription.n_constraints, transcription.layout.size)
    rows, cols = transcription.jacobian_blocks()
    assert all(stop > start for _, start, stop in rows + cols)


def test_verify_is_cached_per_argument_set():
    solution = dl.solve(isolator_problem(), "tr", 21)
    coarse = solution.verify(samples_per_interval=2)
    assert solution.verify(samples_per_interval=2) is coarse  # cached
    fine = solution.verify(samples_per_interval=40)
    assert fine is not coarse and fine.times.size > coarse.times.size  # new arguments, new check
