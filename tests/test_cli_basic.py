"""The dynopt-lite command: JSON document, exit codes, one-line usage errors."""
import json
import subprocess
import sys

import pytest

from dynopt_lite.cli import main

KEYS = {"formulation", "backend", "solver", "nodes", "status", "success", "cost", "design", "iterations",
        "wall_time_s", "n_variables", "n_equality", "n_inequality", "jac_nnz", "verification"}


def test_solve_suspension_json(capsys):
    code = main(["solve", "suspension", "--formulation", "cd", "--backend", "casadi", "--nodes", "101", "--json"])
    out = capsys.readouterr().out
    row = json.loads(out)
    assert code == 0 and row["success"] is True
    assert KEYS <= set(row)
    assert set(row["design"]) == {"k1", "c1", "k2", "c2", "k3", "c3"}
    assert set(row["verification"]) >= {"peak_seat_acceleration", "max_violation"}
    assert set(row["verification"]["max_violation"]) >= {"seat_travel", "front_stroke", "rear_stroke",
                                                         "front_tyre", "rear_tyre", "peak_acceleration"}


@pytest.mark.parametrize("argv", [["solve", "suspension", "--formulation", "rk4"],
                                  ["solve", "suspension", "--formulation", "tr", "--nodes", "1"],
                                  ["solve", "nothing", "--formulation", "tr"],
                                  ["solve", "suspension", "--formulation", "tr", "--backend", "matlab"]])
def test_usage_errors_exit_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        code = main(argv)
        raise SystemExit(code)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    assert err[-1].startswith("dynopt-lite: error:")


def test_module_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "dynopt_lite", "list"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0
    assert "suspension" in result.stdout and "hermite" in result.stdout
