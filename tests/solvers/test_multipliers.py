"""Lagrange multipliers in the problem's units are the prices of the limits, and histories count the
iterations.

A multiplier mu_i of a row at an active bound is -dJ*/d(bound_i) (the convention of
:attr:`dynopt_lite.results.Solution.multipliers`), so for a limit that moves all its rows' bounds
outward together, sum |mu_i| over the rows equals |dJ*/d limit|: checked against central differences
of re-solved optima at the limit times (1 +- 1e-3).
"""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT, isolator_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.multipliers import multiplier_sum

STEP = 1e-3
#: trust-constr stops on its gradient test while its barrier parameter is still sizeable; the price
#: by differences needs the optimum to more digits than the cost change (about 1e-3 of the cost)
TRUST_CONSTR = {"gtol": 1e-10}
BACKENDS = {"casadi": ("ipopt", {}), "scipy": ("trust-constr", TRUST_CONSTR)}


def _central_difference(build, limit, solve):
    plus, minus = (solve(build(limit * (1 + s))) for s in (STEP, -STEP))
    assert plus.success and minus.success
    return (plus.cost - minus.cost) / (2 * STEP * limit)


@pytest.fixture(scope="module", params=list(BACKENDS))
def isolator(request):
    backend = request.param
    solver, options = BACKENDS[backend]
    solve = lambda problem: dl.solve(problem, "hs", 101, backend, solver=solver, **options)  # noqa: E731
    solution = solve(isolator_problem())
    assert solution.success, solution.message
    return backend, solve, solution


def test_displacement_multipliers_are_the_price_of_rattle_space(isolator):
    _, solve, solution = isolator
    mu = solution.multipliers["displacement"]
    assert mu.shape == (101,)
    price = _central_difference(
        lambda limit: isolator_problem(displacement_limit=limit), ISOLATOR_DISPLACEMENT_LIMIT, solve
    )
    assert price < 0  # more rattle space, less transmitted force
    assert multiplier_sum(solution, "displacement") == pytest.approx(abs(price), rel=0.02)


def test_complementarity_to_the_barrier_parameter(isolator):
    """mu_i (g_i - bound) vanishes to the interior point's final barrier parameter (both solvers keep
    mu_i s_i near it), so multipliers vanish where a row is slack."""
    solution = isolator[2]
    transcription = dl.transcribe(solution.problem, "hs", 101)
    values = transcription.constraint_values(solution.z)
    barrier = solution.history[-1]["barrier_parameter"]
    for group in transcription.groups:
        if group.kind not in ("path", "peak"):
            continue
        g = np.ravel(values[group.name])
        slack = np.minimum(g - group.lower, group.upper - g)
        mu = solution.multipliers[group.name]
        assert np.max(np.abs(mu) * slack) <= 2 * barrier, group.name
        assert np.all(mu[g >= group.upper - 1e-9] >= -1e-9) and np.all(mu[g <= group.lower + 1e-9] <= 1e-9)
        assert np.min(slack) < 1e-4  # both groups touch their bounds somewhere
        assert slack[np.argmax(np.abs(mu))] < 1e-4  # where their largest multiplier sits


def test_the_peak_bound_multipliers_sum_to_one(isolator):
    """The cost is beta itself, so dJ*/d beta = 1 is shared among the active min-max rows."""
    _, _, solution = isolator
    assert multiplier_sum(solution, "peak_force") == pytest.approx(1.0, abs=1e-4)


def test_backends_agree_on_the_multipliers():
    casadi = dl.solve(isolator_problem(), "hs", 101, "casadi")
    scipy = dl.solve(isolator_problem(), "hs", 101, "scipy", solver="trust-constr", **TRUST_CONSTR)
    for name in ("displacement", "peak_force", "midpoint_q", "simpson_qd", "initial_state"):
        a, b = casadi.multipliers[name], scipy.multipliers[name]
        assert np.max(np.abs(a - b)) <= 0.03 * np.max(np.abs(a)), name
    assert set(casadi.multipliers) == set(scipy.multipliers)
    assert {"bounds:design", "bounds:peak"} <= set(casadi.multipliers)


def test_slsqp_multipliers_match_ipopt():
    """SLSQP's QP multipliers (SciPy >= 1.15), mapped to the one convention, on a small grid."""
    ipopt = dl.solve(isolator_problem(), "hs", 31, "casadi")
    slsqp = dl.solve(isolator_problem(), "hs", 31, "scipy", solver="slsqp")
    assert slsqp.success and abs(slsqp.cost / ipopt.cost - 1) < 1e-6
    for name in ("displacement", "peak_force", "midpoint_qd", "initial_state"):
        a, b = ipopt.multipliers[name], slsqp.multipliers[name]
        assert np.max(np.abs(a - b)) <= 1e-3 * np.max(np.abs(a)), name


def test_multipliers_in_problem_units_do_not_depend_on_scaling():
    scaled = dl.solve(isolator_problem(), "hs", 51, "casadi")
    unscaled = dl.solve(isolator_problem(), "hs", 51, "casadi", scaling=False)
    for name in ("displacement", "peak_force", "simpson_q"):
        a, b = scaled.multipliers[name], unscaled.multipliers[name]
        assert np.max(np.abs(a - b)) <= 1e-5 * np.max(np.abs(a)), name


# -- the suspension: every active limit ---------------------------------------------------------------
SUSPENSION = {"horizon": 0.6}
#: the limits one override moves (suspension_stroke moves the front and rear stroke bounds together)
LIMIT_GROUPS = {
    "seat_sag": ("seat_sag",),
    "front_sag": ("front_sag",),
    "rear_sag": ("rear_sag",),
    "seat_travel": ("seat_travel",),
    "suspension_stroke": ("front_stroke", "rear_stroke"),
}


@pytest.fixture(scope="module")
def suspension():
    solution = dl.solve(suspension_problem(**SUSPENSION), "hs", 49, "casadi")
    assert solution.success, solution.message
    return solution


@pytest.mark.parametrize("limit", list(LIMIT_GROUPS))
def test_suspension_limit_multipliers_are_their_prices(limit, suspension):
    """Active limits (the sags of seat and front, the strokes): sum |mu| = |dJ*/d limit| within 2 %;
    slack limits: multipliers and price both negligible (below 1e-3 of J* / limit)."""
    problem = suspension.problem
    groups = LIMIT_GROUPS[limit]
    bound = {pc.name: pc.upper for pc in problem.path_constraints}
    bound.update({dc.name: dc.upper for dc in problem.design_constraints})
    value = float(np.max(bound[groups[0]]))
    priced = sum(multiplier_sum(suspension, group) for group in groups)
    solve = lambda problem: dl.solve(problem, "hs", 49, "casadi", initial_guess=suspension)  # noqa: E731
    price = _central_difference(lambda v: suspension_problem(**SUSPENSION, **{limit: v}), value, solve)
    negligible = 1e-3 * suspension.cost / value
    if abs(price) < negligible:
        assert priced < negligible, limit
    else:
        assert priced == pytest.approx(abs(price), rel=0.02), limit


def test_the_suspension_has_active_and_slack_limits(suspension):
    """The instance exercises both branches of the test above."""
    cost = suspension.cost
    assert multiplier_sum(suspension, "seat_sag") * 0.05 > 1e-2 * cost
    assert multiplier_sum(suspension, "seat_travel") * 0.01 < 1e-4 * cost


# -- histories -----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "backend, solver", [("casadi", "ipopt"), ("casadi", "sqpmethod"), ("scipy", "trust-constr"), ("scipy", "slsqp")]
)
def test_history_has_the_start_and_one_entry_per_iteration(backend, solver):
    solution = dl.solve(isolator_problem(), "hs", 31, backend, solver=solver)
    history = solution.history
    assert len(history) == solution.stats["iterations"] + 1
    assert [entry["iteration"] for entry in history] == list(range(len(history)))
    assert history[-1]["objective"] == pytest.approx(solution.cost, rel=1e-6, abs=1e-9)
    assert history[-1]["primal_infeasibility"] < 1e-6 < history[0]["primal_infeasibility"] + 1
    assert history[0]["objective"] > history[-1]["objective"]  # the start's peak force is higher
    if solver in ("ipopt", "trust-constr"):
        assert history[-1]["barrier_parameter"] < history[0]["barrier_parameter"]
    if solver != "slsqp":
        assert history[-1]["dual_infeasibility"] < 1e-6


def test_plot_history_draws_every_reported_quantity():
    import matplotlib

    matplotlib.use("Agg")
    from dynopt_lite.plotting import plot_history

    ipopt = dl.solve(isolator_problem(), "hs", 31, "casadi")
    sqp = dl.solve(isolator_problem(), "hs", 31, "casadi", solver="sqpmethod")
    figure = plot_history([ipopt, sqp])
    objective, primal, dual, barrier = figure.axes[:4]
    assert len(objective.lines) == len(primal.lines) == len(dual.lines) == 2
    assert len(barrier.lines) == 1  # only IPOPT has a barrier parameter
    assert len(objective.lines[0].get_xdata()) == ipopt.stats["iterations"] + 1
    with pytest.raises(TypeError, match="Solution"):
        plot_history([])


@pytest.mark.parametrize("backend, solver", [("casadi", "ipopt"), ("scipy", "slsqp")])
def test_conventional_multipliers_are_the_price_of_rattle_space(backend, solver):
    """The nested formulation goes through the same Solution builder: its displacement rows (the
    integrated response at the grid points) carry the same price, by central differences."""
    solve = lambda problem: dl.solve(problem, "conventional", 101, backend, solver=solver)  # noqa: E731
    solution = solve(isolator_problem())
    assert solution.success, solution.message
    assert len(solution.history) >= solution.stats["iterations"]
    price = _central_difference(
        lambda limit: isolator_problem(displacement_limit=limit), ISOLATOR_DISPLACEMENT_LIMIT, solve
    )
    assert multiplier_sum(solution, "displacement") == pytest.approx(abs(price), rel=0.02)
    assert multiplier_sum(solution, "peak_force") == pytest.approx(1.0, abs=1e-4)
