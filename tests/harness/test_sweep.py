"""Parameter studies on Dask (dynopt_lite.studies): the front and its multiplier slopes, continuation,
multi-start starts, and the faults a study must survive (a killed worker, an interruption, a point
that raises, Dask absent). The studies run on a 2-worker LocalCluster shared by the module."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from dynopt_lite.cli import main  # noqa: E402
from dynopt_lite.compare import get_problem  # noqa: E402
from dynopt_lite.studies import open_client, parse_range, start_specs, sweep  # noqa: E402
from dynopt_lite.studies.starts import perturbed_design, perturbed_trajectory  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
LIMITS = [float(v) for v in np.linspace(0.35, 0.5, 5)]


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of 2 worker processes (one thread, one BLAS thread each), closed after the module."""
    with open_client(workers=2) as dask_client:
        yield dask_client


def _cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


# -- the grid and the starts (no cluster) ---------------------------------------------------------
def test_parse_range_gives_evenly_spaced_values_with_the_ends():
    assert parse_range("displacement_limit=0.3:0.6:4") == ("displacement_limit", pytest.approx([0.3, 0.4, 0.5, 0.6]))
    assert parse_range("speed=1.2") == ("speed", [1.2])
    assert parse_range("speed=1:2:1") == ("speed", [1.0])


def test_seeded_starts_repeat_and_differ():
    """The same seed gives the same start on every call; other indices give other starts; the
    structured starts are the corners of a box around the default design; a trajectory perturbation
    keeps the positions at t = 0 and T."""
    problem = get_problem("isolator")
    first, again = start_specs(4, seed=3), start_specs(4, seed=3)
    designs = [perturbed_design(problem, s).design_start() for s in first]
    assert np.array_equal(designs[0], problem.design_start())
    assert np.array_equal(perturbed_design(problem, again[2]).design_start(), designs[2])
    assert len({tuple(d) for d in designs}) == 4
    corners = [perturbed_design(problem, s).design_start() for s in start_specs(4, "structured", spread=0.1)[1:]]
    ratios = np.log(np.array(corners) / problem.design_start())
    assert np.allclose(np.abs(ratios), 0.1)
    horizon = 2.0
    base = lambda t: (np.ones((2, t.size)), np.zeros((2, t.size)), np.zeros((2, t.size)), None)
    moved = perturbed_trajectory(base, horizon, 2, first[1])
    q, qd, qdd, _ = moved(np.array([0.0, 0.7, horizon]))
    assert np.allclose(q[:, [0, 2]], 1.0) and not np.allclose(q[:, 1], 1.0)
    # qd is the derivative of q: a central difference agrees
    h, t = 1e-6, np.array([0.7])
    assert np.allclose((moved(t + h)[0] - moved(t - h)[0]) / (2 * h), moved(t)[1], atol=1e-6)


# -- studies on the cluster ---------------------------------------------------------------------
def test_isolator_front_is_monotone_and_its_multiplier_slopes_match_the_differences(client):
    """The isolator's front (least peak force against the rattle-space limit): every point succeeds
    and verifies, the cost falls as the limit grows, and dJ*/d limit from the multipliers agrees
    with the central difference of the neighbours within 5 % where the active set is the same."""
    result = sweep("isolator", {"displacement_limit": LIMITS}, formulations="hs", nodes=101, client=client)
    assert all(row["success"] and row["verified"] for row in result.rows), result.table()
    front = result.front("displacement_limit")
    costs = [entry["cost"] for entry in front]
    assert all(b < a for a, b in zip(costs, costs[1:])), costs
    compared = [e for e in front if e["same_active_set"]]
    assert compared, result.table()
    for entry in compared:
        assert entry["slope"] < 0
        assert entry["agrees"], entry
    assert "active set" in result.table().splitlines()[0]


def assert_chain_reaches_the_cold_optima(chained, cold):
    """Every point of a continuation chain after its first is warm-started and reaches the cost of
    the same point solved cold."""
    for warm, independent in zip(chained.rows, cold.rows):
        assert warm["success"] and independent["success"], (warm["message"], independent["message"])
        assert warm["warm_start"] == ("cold" if warm["link"] == 0 else "warm")
        assert warm["cost"] == pytest.approx(independent["cost"], rel=1e-5)


@pytest.mark.slow
def test_continuation_warm_starts_reach_the_independent_optima(client):
    """Continuation along the limit (one chain per formulation, in parallel): every point after the
    first of its chain is warm-started, and reaches the cost of the same point solved cold."""
    values = LIMITS[1:4]
    chained = sweep(
        "isolator",
        {"displacement_limit": values},
        formulations="hs,tr",
        nodes=101,
        continuation="displacement_limit",
        client=client,
        verify=False,
    )
    cold = sweep(
        "isolator", {"displacement_limit": values}, formulations="hs,tr", nodes=101, client=client, verify=False
    )
    assert {row["chain"] for row in chained.rows} == {0, 1}
    assert_chain_reaches_the_cold_optima(chained, cold)


def test_continuation_along_the_horizon_stretches_the_predecessor(client):
    """A chain whose parameter changes the horizon: each point loads its predecessor's Solution on
    the predecessor's own problem and starts from it stretched to the new horizon (warm), reaching
    the cold optimum."""
    values = [4.0, 4.5, 5.0]
    chained = sweep(
        "isolator",
        {"horizon": values},
        formulations="tr",
        nodes=41,
        continuation="horizon",
        client=client,
        verify=False,
    )
    cold = sweep("isolator", {"horizon": values}, formulations="tr", nodes=41, client=client, verify=False)
    assert_chain_reaches_the_cold_optima(chained, cold)


def test_a_point_that_raises_is_a_failed_row_with_its_reason(client):
    result = sweep("isolator", {"horizon": [4.0, -1.0]}, formulations="tr", nodes=41, client=client, verify=False)
    good, bad = result.rows
    assert good["success"]
    assert bad["status"] == "error" and not bad["success"]
    assert "ValueError" in bad["message"] and "horizon" in bad["message"]


def test_a_killed_worker_does_not_lose_a_point(client):
    """A worker process killed (by its pid) while the study runs: Dask reschedules its points and the
    study ends with every point solved."""
    pids = client.run(os.getpid)
    killed = []

    def kill_one(event):
        if event.done >= 1 and not killed:
            busy = [address for address, keys in client.processing().items() if keys] or list(pids)
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(busy[0])

    values = [float(v) for v in np.linspace(0.3, 0.6, 6)]
    result = sweep(
        "isolator",
        {"displacement_limit": values},
        formulations="tr",
        nodes=61,
        client=client,
        verify=False,
        progress=kill_one,
    )
    assert killed
    assert len(result.rows) == len(values)
    assert all(row is not None and row["success"] for row in result.rows)
    client.wait_for_workers(2, timeout=60)


class _Stop(Exception):
    pass


def test_an_interrupted_study_resumes_without_solving_finished_points(client, tmp_path):
    """A study stopped after two points keeps them in --out; the same study run again (on the
    command line, on the same scheduler) reuses them, names them on stderr and solves the rest."""
    values = [0.35, 0.4, 0.45, 0.5]

    def stop_after_two(event):
        if event.done >= 2:
            raise _Stop

    with pytest.raises(_Stop):
        sweep(
            "isolator",
            {"displacement_limit": values},
            formulations="tr",
            nodes=41,
            out=tmp_path,
            client=client,
            progress=stop_after_two,
        )
    finished = sorted(tmp_path.glob("row_*.json"))
    assert len(finished) >= 2
    stored = {json.loads(p.read_text())["row"]["point"]: json.loads(p.read_text())["row"] for p in finished}
    code, out, err = _cli(
        "sweep",
        "isolator",
        "--param",
        "displacement_limit=0.35:0.5:4",
        "--formulations",
        "tr",
        "--nodes",
        "41",
        "--out",
        str(tmp_path),
        "--scheduler",
        client.scheduler.address,
        "--json",
    )
    assert code == 0, err
    rows = json.loads(out)
    assert len(rows) == 4 and all(row["success"] for row in rows)
    assert f"reused {len(finished)} finished point(s)" in err
    for index, row in stored.items():
        assert f"#{index} tr 41 nodes" in err
        assert rows[index]["wall_time_s"] == row["wall_time_s"]  # the stored row, not a new solve
    solved = [line for line in err.splitlines() if line.startswith("[") and "Solve_Succeeded" in line]
    assert len(solved) == 4 - len(finished)


def test_without_dask_the_command_exits_2_naming_the_extra():
    script = textwrap.dedent(
        """
        import sys
        sys.modules["dask"] = None
        sys.modules["distributed"] = None
        from dynopt_lite.cli import main
        sys.exit(main(["sweep", "isolator", "--param", "displacement_limit=0.4:0.5:2"]))
        """
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and 'pip install "dynopt-lite[sweep]"' in lines[0], done.stderr


@pytest.mark.slow
def test_the_suspension_front_on_two_workers_from_the_command_line():
    """Issue 24's acceptance: ``dynopt-lite sweep suspension --param suspension_stroke=...`` with 8
    points on 2 workers: every point succeeds and verifies, the front is monotone, and each point's
    multiplier slope agrees with the central difference of its neighbours within 5 % wherever the
    active set is the same at the three points (the table marks where it changes)."""
    from dynopt_lite.studies import SweepResult

    code, out, err = _cli(
        "sweep",
        "suspension",
        "--param",
        "suspension_stroke=0.046:0.053:8",
        "--formulations",
        "hs",
        "--nodes",
        "201",  # the coarsest of 101, 121, 161 and 201 points on which every point of the front verifies
        "--workers",
        "2",
        "--json",
    )
    assert code == 0, err
    rows = json.loads(out)
    assert len(rows) == 8 and all(row["success"] and row["verified"] for row in rows)
    front = SweepResult(rows=rows, points=[]).front("suspension_stroke")
    costs = [entry["cost"] for entry in front]
    assert all(later <= earlier * (1 + 1e-6) for earlier, later in zip(costs, costs[1:])), costs
    for entry in front:
        if entry["same_active_set"]:
            assert entry["agrees"], entry


def test_the_figures_draw_what_the_rows_hold():
    """The study figures from rows alone: the front with one tangent per point of known slope, the
    effort per metre at every speed, and a histogram counting every successful start."""
    import matplotlib

    matplotlib.use("Agg")
    from dynopt_lite.studies import SweepResult
    from dynopt_lite.studies.plots import plot_cost_of_transport, plot_front, plot_multistart

    def row(index, parameters, cost, slope=None, admissible=True, active=("displacement x1",)):
        return {
            "point": index,
            "parameters": parameters,
            "formulation": "hs",
            "nodes": 41,
            "success": True,
            "cost": cost,
            "slopes": {name: slope for name in parameters},
            "active_set": list(active),
            "start": {"kind": "default" if index == 0 else "random", "index": index},
            "verification": {"admissible": admissible},
        }

    front = SweepResult([row(i, {"limit": 0.1 * (i + 1)}, 1.0 / (i + 1), -1.0) for i in range(4)], points=[])
    ax = plot_front(front, "limit").axes[0]
    assert len(ax.lines) == 1 + 4  # the front and one tangent per point
    speeds = SweepResult([row(i, {"speed": 1.0 + 0.1 * i}, 100.0 * (i + 1)) for i in range(3)], points=[])
    line = plot_cost_of_transport(speeds).axes[0].lines[0]
    assert np.allclose(line.get_xdata(), [1.0, 1.1, 1.2])
    starts = SweepResult([row(i, {}, 10.0 + (i % 2), admissible=i % 2 == 0) for i in range(6)], points=[])
    patches = plot_multistart(starts, bins=4).axes[0].patches
    assert sum(p.get_height() for p in patches) == 6
