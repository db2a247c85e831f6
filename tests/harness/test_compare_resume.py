"""Nothing lost on interruption: ``compare ... --out DIR`` (and ``compare(checkpoint=...)``) stores each
finished row as it completes, and a rerun with the same arguments resumes without solving those
rows again; a rerun with other arguments does not take them."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dynopt_lite import compare as harness
from dynopt_lite.cli import main
from dynopt_lite.events import SolveFinished
from dynopt_lite.examples.oscillator import isolator_problem

ROOT = Path(__file__).resolve().parents[2]


def counting_solve_row(monkeypatch, interrupt_at=None):
    """Replace the harness's solve_row by one that records the formulation of every solve and raises
    KeyboardInterrupt (as Ctrl-C would) when solve number ``interrupt_at`` starts."""
    calls, real = [], harness.solve_row

    def solve_row(problem, formulation, *args, **kwargs):
        calls.append(formulation)
        if len(calls) == interrupt_at:
            raise KeyboardInterrupt
        return real(problem, formulation, *args, **kwargs)

    monkeypatch.setattr(harness, "solve_row", solve_row)
    return calls


def test_interrupted_command_keeps_its_rows_and_resumes(tmp_path, capsys, monkeypatch):
    argv = ["compare", "isolator", "--nodes", "21", "--formulations", "tr,cd", "--out", str(tmp_path), "--json"]
    calls = counting_solve_row(monkeypatch, interrupt_at=2)
    assert main(argv) == 130
    _, err = capsys.readouterr()
    assert "interrupted; 1 finished row(s) kept in" in err
    kept = sorted((tmp_path / "rows").glob("row_*.json"))
    assert [path.name.split("_")[1] for path in kept] == ["tr"]
    first = json.loads(kept[0].read_text())["row"]
    assert first["formulation"] == "tr" and first["success"]
    assert not list((tmp_path / "rows").glob(".partial-*"))  # no half-written file left

    calls = counting_solve_row(monkeypatch)
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert calls == ["cd"]  # the finished row is not solved again
    assert "reused 1 finished row(s)" in err and kept[0].name in err
    assert "[1/2] tr on casadi: Solve_Succeeded, reused the finished row" in err
    rows = json.loads(out)
    assert [row["formulation"] for row in rows] == ["tr", "cd"]
    assert rows[0] == first  # the stored row, bit for bit
    assert json.loads((tmp_path / "table.json").read_text()) == rows
    assert (tmp_path / "solution_tr_casadi.npz").is_file()  # its Solution came back too

    calls = counting_solve_row(monkeypatch)  # other arguments: nothing reused
    assert main([*argv[:2], "--nodes", "31", *argv[4:]]) == 0
    out, err = capsys.readouterr()
    assert calls == ["tr", "cd"] and "reused" not in err
    assert [row["nodes"] for row in json.loads(out)] == [31, 31]
    assert len(list((tmp_path / "rows").glob("row_*.json"))) == 4


def test_checkpoint_of_the_library(tmp_path, monkeypatch):
    """compare(checkpoint=...) interrupted from its progress callback after the first row, then resumed;
    the key tells problems of other parameters and options apart."""

    def stop_after_first_row(event):
        if isinstance(event, SolveFinished) and event.index == 1:
            assert str(event).startswith("[1/2] tr on casadi:") and event.row.formulation == "tr"
            raise KeyboardInterrupt

    problem = isolator_problem()
    with pytest.raises(KeyboardInterrupt):
        harness.compare(
            problem,
            nodes=21,
            formulations="tr,cd",
            backends="casadi",
            checkpoint=tmp_path,
            progress=stop_after_first_row,
        )
    calls = counting_solve_row(monkeypatch)
    result = harness.compare(problem, nodes=21, formulations="tr,cd", backends="casadi", checkpoint=tmp_path)
    assert calls == ["cd"] and [path.name.split("_")[1] for path in result.reused] == ["tr"]
    solutions = result.solutions
    assert solutions[0].cost == result.rows[0].cost and solutions[0].verify().peak is not None
    for changed in ({"parameters": {"displacement_limit": 0.4}}, {"options": {"ipopt": {"ipopt.tol": 1e-9}}}):
        calls.clear()
        harness.compare(problem, nodes=21, formulations="tr", backends="casadi", checkpoint=tmp_path, **changed)
        assert calls == ["tr"], changed


def test_killed_process_keeps_its_finished_rows(tmp_path):
    """A comparison killed (SIGKILL, no clean-up) after its first row is written: every stored row is
    complete, and the rerun reuses them all."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), "MPLBACKEND": "Agg"}
    argv = [
        "compare",
        "suspension",
        "--nodes",
        "101",
        "--formulations",
        "cd,spline,hs",
        "--out",
        str(tmp_path),
        "--quiet",
    ]
    process = subprocess.Popen(
        [sys.executable, "-m", "dynopt_lite", *argv],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rows = tmp_path / "rows"
    deadline = time.monotonic() + 600
    while not list(rows.glob("row_*.json")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    kept = sorted(path.name for path in rows.glob("row_*.json"))
    assert 1 <= len(kept) < 3, kept
    for name in kept:
        assert json.loads((rows / name).read_text())["row"]["success"]
    done = subprocess.run(
        [sys.executable, "-m", "dynopt_lite", *argv[:-1], "--json"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    # 3: every solve succeeds, but 101 points under-resolve the suspension, so some rows are not verified
    assert done.returncode in (0, 3), done.stderr
    assert f"reused {len(kept)} finished row(s)" in done.stderr
    assert all(name in done.stderr for name in kept)
    assert [row["formulation"] for row in json.loads(done.stdout)] == ["cd", "spline", "hs"]
