"""The verdict of :meth:`Solution.verify` on any problem (:mod:`dynopt_lite.verdict`): path and design
constraints with finite limits, boundary conditions and the cost judged by one 5 % rule, and unstable
motions re-simulated in windows sized from their own growth rate.

- the isolator on 4 points (TR): the solver's min-max cost is the grid peak, the re-simulated peak
  is 41 % higher; the verdict names the cost;
- a user-defined cart-pole (OptimTraj's parameters, :mod:`dynopt_lite.examples.cartpole`): HS on
  51 points verifies, on 6 points it does not, and the verdict names the group (the state defect
  at the window ends); an open-loop replay of the sound optimum would refute it;
- the arm and gait rows of ``compare --json`` carry a verdict, True or False.
"""

import json
import math

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import compare, verdict
from dynopt_lite.cli import main
from dynopt_lite.examples.cartpole import CartPole, swing_up_guess, swing_up_problem
from dynopt_lite.problem import BoundaryCondition
from dynopt_lite.simulation import WINDOW_GROWTH, growth_rates, window_starts


def run_json(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, json.loads(out), err


@pytest.fixture(scope="module")
def cartpole_solutions():
    problem = swing_up_problem()
    return {
        nodes: dl.solve(
            problem,
            "hs",
            nodes=nodes,
            initial_guess=swing_up_guess(problem),
            formulation_options={"accelerations": "variables"},
            **compare.SOLVER_OPTIONS["ipopt"],
        )
        for nodes in (51, 6)
    }


# -- one rule -------------------------------------------------------------------------------------
def test_one_tolerance_for_rows_and_verify():
    assert compare.VERIFICATION_TOLERANCE is verdict.VERIFICATION_TOLERANCE == 0.05
    verified, reason = compare.judge_verification({"max_violation": {"a": 0.06, "b": 0.0}}, {"a": 1.0, "b": 1.0})
    assert verified is False and reason.startswith("the re-simulation violates a by 6 %")
    verified, reason = compare.judge_verification({"max_violation": {"a": 0.04}}, {"a": 1.0})
    assert verified is True and "tolerance 5 %" in reason


def test_boundary_scale_of_a_final_state_is_the_state_scale():
    """sum_i |de/dx_i| s_i of e = x(T) - target is s itself, row by row."""
    bc = BoundaryCondition("final", lambda q0, qd0, qT, qdT, p: [qT[0] - 1.0, qT[1], qdT[0], qdT[1]], 4)
    scales = np.array([1.0, 3.0, 0.5, 7.0])
    start, end = (np.zeros(2), np.zeros(2)), (np.array([0.9, 3.1]), np.array([0.1, -0.2]))
    np.testing.assert_allclose(verdict.boundary_scales(bc, start, end, {}, scales), scales, rtol=1e-8)


def test_state_scales_share_a_unit():
    """The cart's metres and the pole's radians are scaled apart; two coordinates in radians share one."""
    q = np.array([[0.0, 1.0, 0.5], [0.0, 3.0, 1.0]])
    qd = np.array([[0.0, 2.0, 0.0], [0.0, -1.0, 5.0]])
    np.testing.assert_allclose(verdict.state_scales(CartPole(), q, qd), [1.0, 3.0, 2.0, 6.0])

    class TwoAngles(CartPole):
        coordinate_units = ("rad", "rad")

    np.testing.assert_allclose(verdict.state_scales(TwoAngles(), q, qd), [3.0, 3.0, 6.0, 6.0])


def test_windows_cover_the_grid_and_keep_their_length():
    grid = np.linspace(0.0, 2.0, 51)
    starts = window_starts(grid, 0.5)
    assert starts[0] == 0 and np.all(np.diff(grid[np.append(starts, 50)]) <= 0.5 + 1e-12)
    assert list(window_starts(grid, math.inf)) == [0]
    assert list(window_starts(np.linspace(0.0, 2.0, 6), 0.1)) == [0, 1, 2, 3, 4]  # one interval at least


def test_growth_rate_of_the_upright_pole():
    """At rest upright the linearized cart-pole grows like exp(lambda t), lambda = sqrt(g (mc + mp) / (l mc))."""
    problem = swing_up_problem()
    p = problem.model.parameters
    rate = growth_rates(problem, [], [0.0], [[0.3], [np.pi]], [[0.0], [0.0]], [[0.0]])
    assert rate[0] == pytest.approx(math.sqrt(p["g"] * (p["mc"] + p["mp"]) / (p["l"] * p["mc"])), rel=1e-10)
    hanging = growth_rates(problem, [], [0.0], [[0.0], [0.0]], [[0.0], [0.0]], [[0.0]])
    assert abs(hanging[0]) < 1e-10  # the hanging pendulum oscillates: no growth


# -- the acceptance lines ----------------------------------------------------------------------------
def test_isolator_on_4_points_is_refuted_by_its_cost(capsys):
    code, row, _ = run_json(capsys, "solve", "isolator", "--formulation", "tr", "--nodes", "4", "--json")
    assert row["success"] is True and row["verified"] is False and code == 3
    assert row["verification_reason"].startswith("cost: the re-simulated cost")
    peak = row["verification"]["peak_transmitted_force"]
    assert peak > 1.05 * row["cost"]  # measured 41 % above
    code, row, _ = run_json(capsys, "solve", "isolator", "--formulation", "tr", "--json")
    assert code == 0 and row["verified"] is True and "cost is within" in row["verification_reason"]


def test_cartpole_sound_optimum_verifies_in_windows(cartpole_solutions):
    solution = cartpole_solutions[51]
    assert solution.success
    check = solution.verify()
    rate = solution.growth_rate()
    assert check.window == pytest.approx(WINDOW_GROWTH / rate) and check.window < solution.problem.horizon
    assert len(check.trajectory.windows) > 1 and check.growth_rate == pytest.approx(rate)
    assert check.verified is True, check.reason
    assert set(check.misses) >= {"cart_position", "initial_state", "final_state", "cost", "state_defect"}
    assert abs(check.cost - solution.cost) <= 0.01 * solution.cost
    # the same optimum replayed open loop ends off the upright rest: the window is what makes it verifiable
    open_loop = solution.verify(window=math.inf)
    assert len(open_loop.trajectory.windows) == 1
    assert open_loop.misses["final_state"].fraction > check.misses["final_state"].fraction


def test_cartpole_on_6_points_is_refuted_with_the_group_named(cartpole_solutions):
    solution = cartpole_solutions[6]
    assert solution.success
    check = solution.verify()
    assert check.verified is False
    worst = max((m for m in check.misses.values() if m.kind != "cost"), key=lambda m: m.fraction)
    assert worst.fraction > verdict.VERIFICATION_TOLERANCE
    assert check.reason.startswith(f"the re-simulation violates {worst.name}")


@pytest.mark.slow
@pytest.mark.parametrize(("problem", "nodes"), [("arm", "11"), ("gait", "21")])
def test_arm_and_gait_rows_carry_a_verdict(capsys, problem, nodes):
    _, rows, _ = run_json(capsys, "compare", problem, "--formulations", "hs", "--nodes", nodes, "--json")
    for row in rows:
        assert row["verified"] in (True, False) and row["verification_reason"]
