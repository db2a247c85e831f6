"""The command line ``dynopt-lite`` on the suspension (in-process through ``main`` and as ``python -m
dynopt_lite``): the JSON document and the tables, the verdict of the re-simulation and the exit
status, one-line usage errors, the report written by ``--out``.

What the verdicts rest on (IPOPT, measured; benchmarks/README.md, "Verification tolerance"): at 101
nodes CD's worst re-simulated violation is about 2 % of its limit (front stroke), within the 5 %
tolerance; at 3 nodes TR "succeeds" with cost 0 while its re-simulation exceeds the rear tyre limit
by about 190 %.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dynopt_lite.cli import main
from dynopt_lite.compare import ROW_KEYS, get_problem
from dynopt_lite.examples.suspension import CONSTRAINT_GROUPS, group_limits
from dynopt_lite.io import load_solution

ROOT = Path(__file__).resolve().parents[2]
#: a small grid where CD and Spline solve the suspension in well under a second
NODES = "101"
#: the default grid, where every formulation's re-simulation verifies (on 101 nodes the grid points
#: miss the peak seat acceleration by up to 16 %, so the verdict refutes the cost: exit status 3)
VERIFIED_NODES = "401"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def check_row(row):
    assert set(ROW_KEYS) <= set(row)
    assert set(row["design"]) == {"k1", "c1", "k2", "c2", "k3", "c3"}
    assert set(row["verification"]) == {"peak_seat_acceleration", "max_violation"}
    assert set(row["verification"]["max_violation"]) == set(CONSTRAINT_GROUPS)
    assert all(value >= 0 for value in row["verification"]["max_violation"].values())


# -- the JSON document and the tables ---------------------------------------------------------------
def test_solve_json(capsys):
    code, out, err = run(
        capsys, "solve", "suspension", "--formulation", "cd", "--backend", "casadi", "--nodes", VERIFIED_NODES, "--json"
    )
    assert code == 0, err
    row = json.loads(out)  # exactly one JSON document
    check_row(row)
    assert (row["formulation"], row["backend"], row["solver"], row["nodes"]) == ("cd", "casadi", "ipopt", 401)
    assert row["success"] is True and row["status"] == "Solve_Succeeded"
    assert row["n_variables"] > 0 and row["jac_nnz"] > 0 and row["iterations"] > 0
    assert row["problem"] == "suspension" and row["parameters"] == {}
    assert row["verified"] is True and "tolerance 5 %" in row["verification_reason"]
    assert "cd on casadi" in err  # progress on stderr


def test_solve_table(capsys):
    code, out, err = run(capsys, "solve", "suspension", "-f", "spline", "--nodes", VERIFIED_NODES)
    assert code == 0, err
    lines = out.splitlines()
    header = lines[0].split()
    assert header[:6] == ["formulation", "backend", "solver", "nodes", "status", "cost"]
    assert lines[1].startswith("-----------")
    assert lines[2].split()[:4] == ["spline", "casadi", "ipopt", VERIFIED_NODES]


# -- the verdict of the re-simulation and the exit status --------------------------------------------
def test_unverified_row_exits_3(capsys):
    """A grid far too coarse for the wheel hop: the solver succeeds, the re-simulation refutes it."""
    code, out, err = run(capsys, "solve", "suspension", "-f", "tr", "--nodes", "3", "--json")
    assert code == 3, err
    row = json.loads(out)
    assert row["success"] is True and row["verified"] is False
    assert "rear_tyre" in row["verification_reason"] and "tolerance 5 %" in row["verification_reason"]
    limits = group_limits(get_problem("suspension"))
    assert row["verification"]["max_violation"]["rear_tyre"] > limits["rear_tyre"]  # measured 190 %
    code, out, _ = run(capsys, "solve", "suspension", "-f", "tr", "--nodes", "3")
    assert code == 3
    header, rule, cells = out.splitlines()[:3]
    assert header.split()[-1] == "verified" and cells.split()[-1] == "no"
    assert "not verified: tr on casadi: the re-simulation violates rear_tyre" in out


def test_failed_solve_exits_1(capsys):
    code, out, err = run(capsys, "solve", "suspension", "-f", "cd", "--nodes", NODES, "--max-iter", "3", "--json")
    assert code == 1
    row = json.loads(out)
    assert not row["success"] and row["status"] == "Maximum_Iterations_Exceeded"
    assert "Traceback" not in err


# -- usage errors --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["solve", "suspension", "-f", "euler"], "formulation must be one of"),
        (["solve", "suspension", "--formulation", "rk4"], "formulation must be one of"),
        (["solve", "suspension", "--formulation", "tr", "--nodes", "1"], "nodes must be >= 3"),
        (["solve", "nothing", "--formulation", "tr"], "problem must be one of 'suspension'"),
        (["solve", "suspension", "-f", "cd", "-b", "matlab"], "backend must be one of"),
        (["solve", "suspension", "-f", "cd", "-b", "scipy", "-s", "ipopt"], "solver for backend 'scipy'"),
        (["solve", "suspension", "-f", "cd", "--nodes", "two"], "--nodes must be an integer"),
        (["solve", "suspension", "-f", "cd", "--nodes", "2"], "nodes must be >= 3"),
        (["solve", "rocket", "-f", "cd"], "problem must be one of 'suspension'"),
        (["solve", "suspension"], "--formulation"),
        (["compare", "suspension", "--formulations", "tr,rk4"], "formulation must be one of"),
        (["compare", "suspension", "--backends", ""], "backends: give at least one"),
        (["compare", "suspension", "--formulations", "tr,tr"], "formulations: 'tr' is given more than once"),
        (["compare", "suspension", "--formulations", "cd, tr,cd"], "formulations: 'cd' is given more than once"),
        (["compare", "suspension", "--backends", "casadi,casadi"], "backends: 'casadi' is given more than once"),
        (["simulate"], "invalid choice"),
        ([], "required"),
    ],
)
def test_usage_errors_exit_2_with_one_line(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
    assert err.startswith("dynopt-lite: error:") and "Traceback" not in err


def test_help_and_list(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "compare" in out
    code, out, _ = run(capsys, "list")
    assert code == 0 and "suspension" in out and "hermite" in out


# -- the report of --out and the entry point -------------------------------------------------------
@pytest.mark.slow
def test_compare_json_and_out(capsys, tmp_path):
    out_dir = tmp_path / "report"
    code, out, err = run(
        capsys,
        "compare",
        "suspension",
        "--nodes",
        VERIFIED_NODES,
        "--formulations",
        "cd,spline",
        "--backends",
        "casadi",
        "--json",
        "--out",
        str(out_dir),
    )
    assert code == 0, err
    rows = json.loads(out)
    assert [row["formulation"] for row in rows] == ["cd", "spline"]
    for row in rows:
        check_row(row)
    for name in ("table.csv", "table.json", "table.txt", "responses.png", "sparsity_cd.png", "sparsity_spline.png"):
        assert (out_dir / name).stat().st_size > 0, name
    assert json.loads((out_dir / "table.json").read_text()) == rows
    header = (out_dir / "table.csv").read_text().splitlines()[0].split(",")
    assert {
        "formulation",
        "cost",
        "design.k1",
        "verification.peak_seat_acceleration",
        "verification.max_violation.rear_tyre",
    } <= set(header)
    assert err.count("[1/2]") == 2 and err.count("[2/2]") == 2  # before and after each solve
    problem = get_problem("suspension")
    for row in rows:  # the solutions, stored by dynopt_lite.io
        solution = load_solution(out_dir / f"solution_{row['formulation']}_casadi.npz", problem)
        assert solution.cost == row["cost"] and solution.nodes == row["nodes"]  # bit for bit
        assert solution.verify().peak == pytest.approx(row["verification"]["peak_seat_acceleration"], rel=1e-6)


@pytest.mark.slow
def test_python_dash_m(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "dynopt_lite",
            "solve",
            "suspension",
            "--formulation",
            "cd",
            "--backend",
            "casadi",
            "--nodes",
            VERIFIED_NODES,
            "--json",
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    check_row(json.loads(done.stdout))
    bad = subprocess.run(
        [sys.executable, "-m", "dynopt_lite", "solve", "suspension", "-f", "nope"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
    listed = subprocess.run(
        [sys.executable, "-m", "dynopt_lite", "list"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert listed.returncode == 0, listed.stderr
    assert "suspension" in listed.stdout and "hermite" in listed.stdout
