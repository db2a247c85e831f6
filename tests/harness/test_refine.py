"""Mesh refinement (dynopt_lite.refine): the splitting rule, the rounds, the limits as statuses, and
Bryson-Denham's state-constrained arc found by refinement with a third of the points of a uniform grid."""

import json

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.models.oscillator import Oscillator
from dynopt_lite.problem import Cost, PathConstraint, Problem
from dynopt_lite.refine import MAX_SPLIT, SAMPLING_ORDER, next_grid, path_violation, split_counts

#: Bryson-Denham's limit l and optimal cost J* = 4 / (9 l)
LIMIT = 1.0 / 9.0
OPTIMUM = 4.0 / (9.0 * LIMIT)


def bryson_denham() -> Problem:
    """x'' = u, x(0) = x(1) = 0, x'(0) = 1, x'(1) = -1, x <= l, minimize 1/2 int u^2 (J* = 4 for l = 1/9).

    The constraint is active on [3 l, 1 - 3 l]: the junctions are at t = 1/3 and 2/3."""
    model = Oscillator(mass=1.0, damping=0.0, stiffness=0.0, force_amplitude=0.0, actuated=True)
    return Problem(
        model,
        1.0,
        initial_state=([0.0], [1.0]),
        final_state=([0.0], [-1.0]),
        path_constraints=[PathConstraint("position", lambda r: r.q[0, :], -np.inf, LIMIT)],
        cost=Cost(integral=lambda r: 0.5 * r.u[0, :] ** 2),
        name="bryson_denham",
    )


def test_split_counts_follow_the_order_and_stay_within_limits():
    tolerance = 1e-6
    estimate = np.array([1e-9, 2e-6, 1e-3, 1.0])
    parts = split_counts(estimate, tolerance, order=4)
    assert parts[0] == 1
    # (e / (tol / 2))^(1/5): 4e0 -> 2 (at least two), 2e3 -> 5, 2e6 -> 19 -> capped
    assert list(parts[1:]) == [2, 5, MAX_SPLIT]


def test_next_grid_splits_evenly_merges_far_below_and_keeps_the_ends():
    t = np.linspace(0.0, 2.0, 9)
    estimate = np.array([1e-3, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12])
    grid = next_grid(t, estimate, 1e-4, order=2, widest=0.5)
    assert grid[0] == 0.0 and grid[-1] == 2.0 and np.all(np.diff(grid) > 0)
    first = grid[grid <= 0.25 + 1e-15]
    assert np.allclose(np.diff(first), np.diff(first)[0])  # the first interval split evenly
    assert first.size - 1 == split_counts(estimate[:1], 1e-4, 2)[0]
    assert np.max(np.diff(grid)) <= 0.5 + 1e-12  # merged, never wider than `widest`
    assert grid.size < t.size + first.size  # some intervals merged


def test_after_a_failed_solve_every_interval_is_halved_and_wide_ones_resolved():
    t = np.array([0.0, 0.1, 0.2, 0.6, 1.0])
    grid = next_grid(t, np.zeros(4), 1e-4, order=2, widest=0.25, failed=True)
    assert np.allclose(grid, [0.0, 0.05, 0.1, 0.15, 0.2, 0.4, 0.6, 0.8, 1.0])
    kept = next_grid(t, np.zeros(4), 1e-4, order=2, widest=0.25)
    assert np.max(np.diff(kept)) <= 0.25 and kept.size >= 5  # wide intervals split, no merge above 0.25


def test_the_sampled_measure_splits_at_second_order_whatever_the_method():
    t = np.linspace(0.0, 1.0, 5)
    sampled = np.array([0.0, 4e-4, 0.0, 0.0])  # (4e-4 / (1e-4 / 2))^(1/2) = 2.83 -> 3 parts
    grid = next_grid(t, np.zeros(4), 1e-4, order=4, widest=1.0, sampled=sampled)
    assert SAMPLING_ORDER == 1
    assert np.sum((grid > 0.25 - 1e-12) & (grid < 0.5 + 1e-12)) == 3 + 1
    by_order = next_grid(t, sampled, 1e-4, order=4, widest=1.0)  # the same number as a local error
    assert by_order.size < grid.size


def test_a_run_of_quiet_intervals_thins_to_the_widest_allowed():
    # 12 intervals of 1/12 s far below the tolerance; widest 0.15 s: pairs (1/6 s) would be too wide,
    # the run is re-gridded with ceil(1 / 0.15) = 7 intervals
    t = np.linspace(0.0, 1.0, 13)
    grid = next_grid(t, np.full(12, 1e-12), 1e-4, order=2, widest=0.15)
    assert grid.size == 8 and np.allclose(np.diff(grid), 1 / 7)
    # a run whose predicted error would grow above the margin keeps its points
    kept = next_grid(t, np.full(12, 5e-6), 1e-4, order=2, widest=0.15)
    assert np.array_equal(kept, t)


@pytest.fixture(scope="module")
def bryson_denham_uniform():
    """The smallest uniform HS grid of 101, 201, 401 points with |J - 4| <= 1e-6 (its node count)."""
    problem = bryson_denham()
    for nodes in (101, 201, 401):
        solution = dl.solve(problem, "hs", nodes)
        assert solution.success, solution.message
        if abs(solution.cost - OPTIMUM) <= 1e-6:
            return nodes
    pytest.fail("no uniform grid of 101, 201, 401 points reaches |J - 4| <= 1e-6")


def test_bryson_denham_refinement_needs_a_third_of_the_uniform_points(bryson_denham_uniform):
    solution = dl.solve(bryson_denham(), "hs", 21, mesh_tolerance=1e-8, mesh_max_rounds=10)
    refinement = solution.refinement
    assert solution.success and refinement.converged, refinement
    assert abs(solution.cost - OPTIMUM) <= 1e-6
    assert solution.nodes <= bryson_denham_uniform / 3, (solution.nodes, bryson_denham_uniform)
    assert refinement.rounds[0].nodes == 21 and refinement.rounds[-1].nodes == solution.nodes
    assert refinement.rounds[-1].max_estimate <= 1e-8 < refinement.rounds[0].max_estimate
    # the points gather at the junctions t = 1/3 and 2/3
    narrow = solution.t[:-1][np.diff(solution.t) < 0.5 * np.max(np.diff(solution.t))]
    assert np.min(np.abs(narrow - 1 / 3)) < 0.05 and np.min(np.abs(narrow - 2 / 3)) < 0.05


def test_the_junction_shows_as_a_violation_between_the_grid_points():
    solution = dl.solve(bryson_denham(), "hs", 21)
    violation = path_violation(solution)
    assert violation.shape == (20,)
    worst = np.argmax(violation)
    assert violation[worst] > 1e-5
    assert (
        abs(0.5 * (solution.t[worst] + solution.t[worst + 1]) - 1 / 3) < 0.1
        or abs(0.5 * (solution.t[worst] + solution.t[worst + 1]) - 2 / 3) < 0.1
    )


def test_refine_is_solve_with_mesh_tolerance_and_records_every_round():
    problem = isolator_problem()
    start = dl.solve(problem, "tr", 21)
    refined = dl.refine(start, 1e-3, max_rounds=4)
    direct = dl.solve(problem, "tr", 21, mesh_tolerance=1e-3, mesh_max_rounds=4)
    assert refined.refinement.status == direct.refinement.status
    assert [r.nodes for r in refined.refinement.rounds] == [r.nodes for r in direct.refinement.rounds]
    assert np.array_equal(refined.t, direct.t)
    assert abs(refined.cost - direct.cost) <= 1e-8 * abs(direct.cost)
    for r in refined.refinement.rounds:
        assert r.nodes >= 3 and r.time_s > 0 and np.isfinite(r.cost) and r.max_estimate >= 0
    document = refined.refinement.to_json()
    assert json.loads(json.dumps(document)) == document
    assert document["total_time_s"] == pytest.approx(sum(r["time_s"] for r in document["rounds"]))


def test_limits_are_statuses_not_exceptions():
    start = dl.solve(isolator_problem(), "tr", 21)
    by_rounds = dl.refine(start, 1e-12, max_rounds=1)
    assert by_rounds.refinement.status == "max_rounds" and len(by_rounds.refinement.rounds) == 2
    by_nodes = dl.refine(start, 1e-12, max_nodes=25)
    assert by_nodes.refinement.status == "max_nodes" and by_nodes.nodes == 21
    assert by_nodes.success and not by_nodes.refinement.converged


def test_a_converged_start_is_returned_as_it_is():
    start = dl.solve(isolator_problem(), "hs", 41)
    refined = dl.refine(start, 1.0)
    assert refined.refinement.converged and len(refined.refinement.rounds) == 1
    assert np.array_equal(refined.t, start.t)


@pytest.mark.slow
def test_cli_refines_the_suspension_with_hs(capsys):
    from dynopt_lite.cli import main

    code = main(["solve", "suspension", "--formulation", "hs", "--mesh-tolerance", "1e-4", "--json", "--quiet"])
    row = json.loads(capsys.readouterr().out)
    assert code == 0, row["message"]
    assert row["success"] and row["verified"], row["verification_reason"]
    mesh = row["mesh_refinement"]
    assert mesh["status"] == "converged" and mesh["rounds"][-1]["nodes"] == row["nodes"]
    assert mesh["rounds"][-1]["max_estimate"] <= 1e-4


@pytest.mark.slow
@pytest.mark.parametrize(("example", "tolerance"), [("arm", 1e-3), ("gait", 3e-6)])
def test_refining_the_default_grid_meets_four_times_the_points(example, tolerance):
    """From the example's default grid to a tolerance that refines it: a verified optimum within
    0.5 % of the cost on a uniform grid of four times the default intervals."""
    from dynopt_lite.compare import default_nodes, solve_row

    nodes = default_nodes(example)
    row, refined = solve_row(example, "hs", "casadi", nodes, options={"mesh_tolerance": tolerance})
    assert refined.success and refined.refinement.converged, refined.refinement
    assert len(refined.refinement.rounds) > 1 and refined.nodes != nodes  # it refined
    assert row.verified, row.verification_reason
    fine, _ = solve_row(example, "hs", "casadi", 4 * (nodes - 1) + 1)
    assert fine.success
    assert abs(refined.cost - fine.cost) <= 5e-3 * abs(fine.cost)


def test_path_violation_takes_the_first_order_states_between_the_grid_points():
    from dynopt_lite.models.activation import ForceActivation

    problem = Problem(
        ForceActivation(Oscillator(actuated=True), 0.2),
        2.0,
        initial_state=([0.1], [0.0], [0.0]),
        path_constraints=[PathConstraint("acceleration", lambda r: r.qdd[0, :], -0.5, 0.5)],
        cost=Cost(integral=lambda r: 0.5 * (r.q[0, :] ** 2 + r.u[0, :] ** 2)),
        name="activated_oscillator",
    )
    solution = dl.solve(problem, "tr", 21)
    assert solution.success, solution.message
    violation = path_violation(solution)
    assert violation.shape == (20,) and np.all(np.isfinite(violation)) and np.all(violation >= 0)
