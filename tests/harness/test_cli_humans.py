"""The command line on the digital-human examples (``solve arm``, ``solve gait``), their problem options
(``--load``, ``--speed``) and the failure diagnostics of every problem.

Grids and what the assertions rest on (IPOPT from the examples' initial guesses, measured):

- arm, TR (accelerations as variables) at 11 nodes: 14 iterations, effort 0.038454 s, 3.9 % above
  the converged J* = 0.037013 of tests/examples/test_arm_task.py (second order: about four times its 1.04 % at
  21 nodes; lesson 10 allows 8 % at 11 nodes). The optimal torques re-simulated in 0.1 s windows from
  the grid states end 1.6 mm from the target (CD: 4.7 mm at 11 nodes), well inside the task's 1 cm;
  the open-loop replay of the whole second ends 0.58 m off (errors grow like exp(20 t)), which the row
  reports separately. With a 5 kg load the effort is 0.0960 s (2.5 times the 2 kg effort). The verdict
  of ``verify()`` (windows of 2 / lambda from the growth rate lambda of about 25 1/s: one 0.1 s interval
  each) refutes both: the re-simulated state at the window ends misses the grid state by 41 % (2 kg)
  and 78 % (5 kg) of the range of the joint velocities, so the rows are "not verified", exit status 3.
- gait, HS at 21 nodes: 38 iterations, J = 1206.9 at V = 1.2 m/s and 2040.6 N^2 m^2 s at 1.5 m/s.
- failed solves: --max-iter 3 (suspension CD at 101 nodes, the gait HS at 21 nodes): the equations of
  motion are the worst-violated group.
Each solve takes a few seconds with its verification (the arm's open-loop replay is the slowest part).
"""

import contextlib
import io
import json
import math

import numpy as np
import pytest

from dynopt_lite.cli import main
from dynopt_lite.compare import ROW_KEYS
from dynopt_lite.examples.arm import TARGET
from dynopt_lite.examples.gait import STEP_LENGTH

ARM_NODES = "11"
GAIT_NODES = "21"
EFFORT_LIMIT = 0.037013  # s, J* of the arm (tests/examples/test_arm_task.py)
EFFORT_RTOL_TR_11 = 0.08  # TR at 11 nodes: measured +3.9 %
GRIP_TOLERANCE = 0.01  # m, the task's 1 cm (windowed re-simulation measured 1.6 mm)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def solve_json(capsys, *argv):
    code, out, err = run(capsys, "solve", *argv, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def arm_row():
    """``solve arm`` with TR at 11 nodes and the default 2 kg load, as its JSON row."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["solve", "arm", "--formulation", "tr", "--nodes", ARM_NODES, "--json"])
    assert code == 3, err.getvalue()  # solved, not verified (see the module docstring)
    assert "arm: tr on casadi (ipopt), 11 nodes" in err.getvalue()
    return json.loads(out.getvalue())


@pytest.mark.slow
def test_solve_arm_json(arm_row):
    row = arm_row
    assert set(ROW_KEYS) <= set(row) and "final_grip_position" in row and "diagnostics" in row
    assert (row["problem"], row["formulation"], row["backend"], row["solver"], row["nodes"]) == (
        "arm",
        "tr",
        "casadi",
        "ipopt",
        11,
    )
    assert row["success"] and row["design"] == {} and row["diagnostics"] == []
    assert row["verified"] is False and "state_defect" in row["verification_reason"]
    assert row["cost"] == pytest.approx(EFFORT_LIMIT, rel=EFFORT_RTOL_TR_11)
    grip = row["final_grip_position"]
    assert len(grip) == 3 and all(math.isfinite(v) for v in grip)
    distance = float(np.linalg.norm(np.subtract(grip, TARGET)))
    assert distance < GRIP_TOLERANCE
    check = row["verification"]
    assert check["final_grip_error_m"] == pytest.approx(distance, rel=1e-9)
    assert check["windows"] == 10 and check["window_s"] == pytest.approx(0.1)
    assert set(check["max_violation"]) == {"final_grip_position", "final_state"}
    # the open-loop replay is reported too, labelled: finite, and far worse than the windowed check
    assert len(check["open_loop_final_grip_position"]) == 3
    assert math.isfinite(check["open_loop_final_grip_error_m"])
    assert check["open_loop_final_grip_error_m"] > check["final_grip_error_m"]
    assert check["open_loop_min_growth_rate_1_s"] > 10.0
    assert {"joint_range", "final_grip_position", "final_state"} <= set(check["open_loop_max_violation"])


@pytest.mark.slow
def test_load_changes_the_effort_and_table(capsys, arm_row):
    """``--load 5`` in the human output: the table's cost and windowed grip error, and the note on the
    open loop."""
    code, out, err = run(capsys, "solve", "arm", "-f", "tr", "--nodes", ARM_NODES, "--load", "5")
    assert code == 3, err  # solved, not verified
    assert "arm (load_mass = 5 kg)" in err
    lines = out.splitlines()
    assert lines[0].split()[:6] == ["formulation", "backend", "solver", "nodes", "status", "cost"]
    assert "re-sim final_grip_error_m" in lines[0] and "open-loop unstable" in out
    cells = lines[2].split()
    assert cells[:5] == ["tr", "casadi", "ipopt", "11", "Solve_Succeeded"]
    heavy_cost, heavy_grip_error = float(cells[5]), float(cells[6])
    assert heavy_cost > 2 * arm_row["cost"]  # measured 0.0960 against 0.0385
    assert heavy_grip_error < GRIP_TOLERANCE


@pytest.mark.slow
def test_solve_gait_json_and_speed(capsys):
    slow = solve_json(capsys, "gait", "-f", "hs", "--nodes", GAIT_NODES)
    fast = solve_json(capsys, "gait", "-f", "hs", "--nodes", GAIT_NODES, "--speed", "1.5")
    for row in (slow, fast):
        assert set(ROW_KEYS) <= set(row)
        assert row["problem"] == "gait" and row["success"] and row["design"] == {}
        check = row["verification"]
        assert {
            "landing_error_m",
            "final_foot_position",
            "periodicity_residual_q_rad",
            "periodicity_residual_qd_rad_s",
            "admissible",
            "max_violation",
        } <= set(check)
        assert check["landing_error_m"] == pytest.approx(
            math.hypot(check["final_foot_position"][0] - STEP_LENGTH, check["final_foot_position"][1]), rel=1e-9
        )
        assert check["grid_periodicity_residual"] < 1e-6
        assert {"periodicity", "landing", "foot_clearance", "knee_flexion"} <= set(check["max_violation"])
    assert slow["cost"] == pytest.approx(1206.86, rel=1e-3)
    assert fast["cost"] == pytest.approx(2040.56, rel=1e-3)  # a shorter, faster step costs more


@pytest.mark.parametrize(
    "argv, fragments",
    [
        (["solve", "gait", "-f", "hs", "--load", "3"], ["--load", "'arm'", "'gait'"]),
        (["solve", "suspension", "-f", "cd", "--speed", "1.0"], ["--speed", "'gait'", "'suspension'"]),
        (["solve", "arm", "-f", "tr", "--speed", "1.0"], ["--speed", "'gait'", "'arm'"]),
        (["compare", "gait", "--load", "3"], ["--load", "'arm'"]),
        (["solve", "arm", "-f", "tr", "--load", "-1"], ["--load", "from 0 to 10 kg", "'-1'"]),
        (["solve", "arm", "-f", "tr", "--load", "10.5"], ["--load", "from 0 to 10 kg", "'10.5'"]),
        (["solve", "arm", "-f", "tr", "--load", "nan"], ["--load", "finite"]),
        (["solve", "arm", "-f", "tr", "--load", "heavy"], ["--load", "number", "kg"]),
        (["solve", "gait", "-f", "tr", "--speed", "inf"], ["--speed", "finite", "m/s"]),
        (["solve", "gait", "-f", "tr", "--speed", "-1.2"], ["--speed", "from 0.5 to 2 m/s"]),
        (["solve", "gait", "-f", "tr", "--speed", "2.5"], ["--speed", "from 0.5 to 2 m/s", "'2.5'"]),
    ],
)
def test_usage_errors(capsys, argv, fragments):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert all(fragment in lines[0] for fragment in fragments), lines[0]


def test_list_shows_the_new_problems(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0
    assert "suspension, arm, gait" in out and "--load" in out and "--speed" in out


def _check_diagnostics(entries, horizon):
    assert entries, "a failed solve names its worst-violated groups"
    amounts = [e["violation"] for e in entries]
    assert amounts == sorted(amounts, reverse=True) and all(a > 0 for a in amounts)
    for entry in entries:
        assert set(entry) == {"group", "time_s", "violation"}
        assert entry["time_s"] is None or 0.0 <= entry["time_s"] <= horizon + 1e-12


def test_failed_suspension_solve_prints_diagnostics(capsys):
    code, out, err = run(capsys, "solve", "suspension", "-f", "cd", "--nodes", "101", "--max-iter", "3")
    assert code == 1 and "Traceback" not in err
    table, _, tail = out.partition("worst-violated constraint groups at the grid points")
    assert tail, out
    header = tail.splitlines()[1].split()
    assert header[0] == "group" and "violation" in header and "t" in header
    assert tail.splitlines()[3].split()[0] == "eom"  # measured: 383 N at t = 0.45 s
    code, out, _ = run(capsys, "solve", "suspension", "-f", "cd", "--nodes", "101", "--max-iter", "3", "--json")
    row = json.loads(out)
    assert code == 1 and not row["success"]
    _check_diagnostics(row["diagnostics"], 1.0)
    assert row["diagnostics"][0]["group"] == "eom" and row["diagnostics"][0]["time_s"] is not None


def test_failed_gait_solve_diagnostics(capsys):
    code, out, err = run(capsys, "solve", "gait", "-f", "hs", "--nodes", GAIT_NODES, "--max-iter", "3", "--json")
    row = json.loads(out)
    assert code == 1 and row["status"] == "Maximum_Iterations_Exceeded"
    _check_diagnostics(row["diagnostics"], 0.5)
    groups = [e["group"] for e in row["diagnostics"]]
    # the equations of motion, at the nodes or the midpoints, are the worst group after 3 iterations
    assert groups[0] in ("eom", "eom_mid") and "periodicity" in groups
    assert row["verification"] is not None  # the re-simulation still reports
