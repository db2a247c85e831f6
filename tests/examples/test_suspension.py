"""The 5-DOF suspension design benchmark (docs/suspension_5dof.md) by every
formulation, through the comparison harness.

What the numbers rest on (IPOPT, measured; see dynopt_lite/compare.py):
* on the default grid (401 nodes, h = 6.25 ms) the seven optimal costs spread by 0.53 % (CD lowest),
  the re-simulated peaks lie within 0.6 % of the costs and the worst re-simulated violation is 1.0 %
  of its limit (CD's rear tyre); at 201 nodes the spread is 2.5 % and CD's rear tyre is 6 % over;
* at 101 nodes (h = 25 ms, omega_hop h = 1.6) TR's grid response of the fine optimum is off by about
  half the tyre-deflection limit, TR's grid problem has no feasible point IPOPT can find, and the
  design it returns re-simulates at three to four times the fine-grid peak;
* SciPy against CasADi: on the first 0.6 s at 49 nodes SLSQP reaches IPOPT's optimum to 2e-7 for
  every formulation (trust-constr, the SciPy default, needs hundreds of iterations of about a second
  each on this problem: too slow for a test).
"""

import json

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.compare import ROW_KEYS, compare, format_table, solve_row
from dynopt_lite.datafiles import load_data
from dynopt_lite.examples.suspension import (
    CONSTRAINT_GROUPS,
    DEFAULT_NODES,
    DESIGN_GROUPS,
    PATH_GROUPS,
    group_limits,
    suspension_problem,
)
from dynopt_lite.results import check_design

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
#: the cross-backend instance: the first 0.6 s of the ride (both wheels over the bump) at h = 12.5 ms,
#: small enough for SciPy's dense SLSQP (8 to 40 iterations, about a minute for all seven formulations;
#: trust-constr needs hundreds of iterations of about a second each here, see compare.py)
SHORT = {"horizon": 0.6}
SHORT_NODES = 49


@pytest.fixture(scope="module")
def problem():
    return suspension_problem()


@pytest.fixture(scope="module")
def limits(problem):
    return group_limits(problem)


@pytest.fixture(scope="module")
def default_grid(problem):
    """All seven formulations on CasADi/IPOPT at the default grid: (rows, solutions)."""
    result = compare(problem, nodes=DEFAULT_NODES, backends=["casadi"])
    return result.rows, result.solutions


# -- the problem as specified ----------------------------------------------------------------------
def test_problem_is_the_benchmark(problem):
    data = load_data("suspension_5dof")
    spec = data["design_variables"]
    assert problem.design_names == spec["names"] == ["k1", "c1", "k2", "c2", "k3", "c3"]
    for variable in problem.design:
        entry = spec[variable.name]
        assert (variable.lower, variable.upper, variable.start) == (entry["lower"], entry["upper"], entry["start"])
    assert problem.horizon == data["horizon"]["T"]["value"] == 2.5
    np.testing.assert_array_equal(problem.initial_state[0], np.zeros(5))
    np.testing.assert_array_equal(problem.initial_state[1], np.zeros(5))
    groups = data["constraint_groups"]
    assert [pc.name for pc in problem.path_constraints] == list(PATH_GROUPS)
    assert set(PATH_GROUPS) | {problem.cost.peak_name} == set(groups["pointwise"])
    assert [dc.name for dc in problem.design_constraints] == list(DESIGN_GROUPS) == list(groups["static"])
    assert set(CONSTRAINT_GROUPS) == set(groups["pointwise"]) | set(groups["static"])


def test_limits_come_from_the_data_file(problem, limits):
    model = problem.model
    p = model.parameters
    W_f = p["g"] * (p["m2"] * p["b"] + p["m1"] * (p["b"] + p["d"])) / (p["a"] + p["b"])
    W_r = p["g"] * (p["m2"] * p["a"] + p["m1"] * (p["a"] - p["d"])) / (p["a"] + p["b"])
    assert limits == pytest.approx(
        {
            "seat_travel": 0.01,
            "front_stroke": 0.05,
            "rear_stroke": 0.05,
            "front_tyre": (W_f + p["m4"] * p["g"]) / p["k4"],
            "rear_tyre": (W_r + p["m5"] * p["g"]) / p["k5"],
            "seat_sag": 0.05,
            "front_sag": 0.12,
            "rear_sag": 0.12,
        },
        rel=1e-12,
    )
    for pc in problem.path_constraints:  # symmetric: |delta_i| <= limit
        assert float(pc.lower) == -float(pc.upper)
    sags = {dc.name: dc.fn(problem.parameters(problem.design_start()))[0] for dc in problem.design_constraints}
    assert sags == pytest.approx({"seat_sag": p["m1"] * p["g"] / 2e4, "front_sag": W_f / 3e4, "rear_sag": W_r / 3e4})


def test_overrides_for_widgets():
    varied = suspension_problem(h=0.03, v=15.0, seat_travel=0.02, suspension_stroke=0.08, rear_sag=0.1, k1=3e4)
    assert varied.model.parameters["h"] == 0.03 and varied.model.parameters["v"] == 15.0
    limits = group_limits(varied)
    assert (limits["seat_travel"], limits["front_stroke"], limits["rear_stroke"], limits["rear_sag"]) == (
        0.02,
        0.08,
        0.08,
        0.1,
    )
    assert varied.design_start()[0] == 3e4
    with pytest.raises(ValueError, match="allowed: h, v"):
        suspension_problem(bump_height=0.1)
    with pytest.raises(ValueError, match="seat_travel"):
        suspension_problem(seat_travel=-0.01)
    with pytest.raises(ValueError, match="k1"):
        suspension_problem(k1=1.0)  # below the lower bound
    with pytest.raises(ValueError, match="speed"):
        suspension_problem(v=0.0)


def test_starting_design_is_infeasible(problem, limits):
    check = check_design(problem)
    assert check.max_violation["seat_travel"] > 0.1 * limits["seat_travel"]
    assert check.max_violation["rear_tyre"] > 0.1 * limits["rear_tyre"]


# -- the default grid: all seven formulations ----------------------------------------------------------
def test_default_grid_is_fine_enough():
    assert DEFAULT_NODES >= 201
    assert suspension_problem().horizon / (DEFAULT_NODES - 1) <= 0.015  # the benchmark's h bound


@pytest.mark.slow
def test_every_formulation_succeeds_on_the_default_grid(default_grid):
    rows, _ = default_grid
    assert [row["formulation"] for row in rows] == list(FORMULATIONS)
    for row in rows:
        assert row["success"], (row["formulation"], row["status"], row["message"])
        assert set(ROW_KEYS) <= set(row)
        assert set(row["design"]) == {"k1", "c1", "k2", "c2", "k3", "c3"}
        assert set(row["verification"]["max_violation"]) == set(CONSTRAINT_GROUPS)
    json.dumps([row.to_json() for row in rows], allow_nan=False)  # JSON types only
    assert "hermite" in format_table(rows)


@pytest.mark.slow
def test_all_formulations_reach_the_same_peak(default_grid):
    costs = {row["formulation"]: row["cost"] for row in default_grid[0]}
    assert max(costs.values()) / min(costs.values()) - 1 < 0.015, costs
    # TR and Newmark's average acceleration are the same method, so is the conventional formulation
    assert costs["newmark"] == pytest.approx(costs["tr"], rel=1e-5)
    assert costs["conventional"] == pytest.approx(costs["tr"], rel=1e-5)
    # the cost is the peak at the grid points
    for row, solution in zip(*default_grid):
        assert np.max(np.abs(solution.qdd[0])) == pytest.approx(row["cost"], rel=1e-6)


@pytest.mark.slow
def test_resimulation_confirms_every_optimum(default_grid, limits):
    for row in default_grid[0]:
        check = row["verification"]
        assert abs(check["peak_seat_acceleration"] / row["cost"] - 1) < 0.03, row["formulation"]
        for group, limit in limits.items():
            assert check["max_violation"][group] <= 0.03 * limit, (row["formulation"], group)


@pytest.mark.slow
def test_the_optimum_repairs_the_starting_design(default_grid, problem, limits):
    start = check_design(problem)
    for row in default_grid[0]:
        optimum = row["verification"]["max_violation"]
        for group in ("seat_travel", "rear_tyre"):
            assert start.max_violation[group] > 0.1 * limits[group] > 3 * optimum[group]
        assert all(optimum[group] == 0.0 for group in DESIGN_GROUPS)
        assert row["verification"]["peak_seat_acceleration"] < start.peak
        # the seat spring sits on its static-sag limit
        assert row["design"]["k1"] == pytest.approx(80 * 9.81 / 0.05, rel=1e-6)


# -- the coarse grid -------------------------------------------------------------------------------
@pytest.mark.slow
def test_coarse_grid_underresolves_the_wheel_hop(default_grid, limits):
    """TR's own response of the fine-grid optimum, at N = 100 and at N = 400, against the truth."""
    rows, solutions = default_grid
    optimum = suspension_problem().with_design(solutions[1].design_vector)  # TR's optimum
    errors = {}
    for nodes in (101, 401):
        grid = dl.simulate_formulation(optimum, "tr", nodes)
        q, qd, qdd, u = solutions[1].verify().trajectory(grid.t)
        truth = dl.Response(grid.t, q, qd, qdd, u, grid.response().p)
        errors[nodes] = {
            pc.name: float(np.max(np.abs(pc.fn(grid.response()) - pc.fn(truth)))) / limits[pc.name]
            for pc in optimum.path_constraints
        }
    assert errors[101]["front_tyre"] > 0.3 and errors[101]["rear_tyre"] > 0.3
    assert max(errors[401].values()) < 0.05


@pytest.mark.slow
def test_coarse_grid_gives_a_wrong_design(default_grid):
    """At N = 100 TR's optimization returns a design whose re-simulated peak is far above the optimum
    (IPOPT finds no feasible point of TR's grid problem; the iteration limit keeps the test short)."""
    fine = min(row["verification"]["peak_seat_acceleration"] for row in default_grid[0])
    row, solution = solve_row(suspension_problem(), "tr", "casadi", nodes=101, options={"ipopt.max_iter": 100})
    assert not row["success"]
    assert row["verification"]["peak_seat_acceleration"] > 1.5 * fine, row


# -- SciPy and CasADi --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_casadi():
    problem = suspension_problem(**SHORT)
    return problem, {f: solve_row(problem, f, "casadi", SHORT_NODES)[1] for f in FORMULATIONS}


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:SLSQP is dense")
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_scipy_and_casadi_reach_the_same_optimum(formulation, short_casadi):
    problem, casadi = short_casadi
    reference = casadi[formulation]
    assert reference.success, reference.message
    solution = dl.solve(problem, formulation, SHORT_NODES, "scipy", solver="slsqp")
    assert solution.success, solution.message
    assert abs(solution.cost / reference.cost - 1) < 5e-3
    for name, value in reference.design.items():
        assert abs(solution.design[name] / value - 1) < 2e-2, name


@pytest.mark.slow
def test_trust_constr_reaches_the_same_optimum(short_casadi):
    """SciPy's default solver too: trust-constr (exact sparse derivatives) on CD at the same instance,
    measured 73 iterations and 2e-5 above IPOPT's cost (it stops on its gradient test while its
    barrier parameter is still not zero)."""
    problem, casadi = short_casadi
    solution = dl.solve(problem, "cd", SHORT_NODES, "scipy", solver="trust-constr")
    assert solution.success, solution.message
    assert 0 <= solution.cost / casadi["cd"].cost - 1 < 1e-4
