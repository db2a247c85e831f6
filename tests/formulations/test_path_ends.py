"""Path constraints without their end points: ``PathConstraint(..., ends=False)``.

Such a group is imposed at the interior grid points only (the boundary conditions fix it at t = 0
and T). Checked for every formulation: exactly the rows at t = 0 and T are left out of the group's
bounds, row times and values (no row at an HS midpoint or a Hermite Gauss point is ever a path row),
the other groups are unchanged, the symbolic trace has as many rows, and the solve, its grid check,
its multipliers and the re-simulation check follow; a non-bool value is refused naming the field.
"""

import casadi as ca
import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import xp
from dynopt_lite.examples.gait import step_problem
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.formulations import FORMULATIONS, SIMULTANEOUS, formulation_entry
from dynopt_lite.results import check_design

NODES = 11


def _problem(ends: bool):
    """The isolator with a second, two-row path group ("state": q and qd, loose bounds)."""
    base = isolator_problem()
    state = dl.PathConstraint(
        "state", lambda r: xp.stack([r.q[0, :], r.qd[0, :]], like=r.q), -10.0, 10.0, size=2, ends=ends
    )
    return base.replace(path_constraints=[*base.path_constraints, state])


def _transcriptions(name):
    entry = formulation_entry(name)
    return entry(_problem(True), NODES), entry(_problem(False), NODES)


def _group(groups, name):
    return next(g for g in groups if g.name == name)


@pytest.mark.parametrize("name", FORMULATIONS)
def test_the_option_drops_exactly_the_end_rows(name):
    full, interior = _transcriptions(name)
    a, b = _group(full.groups, "state"), _group(interior.groups, "state")
    t = np.linspace(0.0, full.problem.horizon, NODES)
    assert a.size == 2 * NODES and b.size == 2 * (NODES - 2)
    np.testing.assert_array_equal(a.times, np.repeat(t, 2))
    np.testing.assert_array_equal(b.times, np.repeat(t[1:-1], 2))
    np.testing.assert_array_equal(b.lower, np.full(b.size, -10.0))
    np.testing.assert_array_equal(b.upper, np.full(b.size, 10.0))
    # every other group keeps its size and bounds; the groups after "state" move up by 4 rows
    for ga in full.groups:
        gb = _group(interior.groups, ga.name)
        if ga.name != "state":
            assert gb.size == ga.size
            np.testing.assert_array_equal(gb.lower, ga.lower)
            assert gb.start == ga.start - (4 if ga.start > a.start else 0)


@pytest.mark.parametrize("name", SIMULTANEOUS)
def test_values_are_the_interior_rows(name):
    full, interior = _transcriptions(name)
    z = np.random.default_rng(7).normal(size=full.layout.size)
    _, g_full = full.evaluate(z)
    _, g_interior = interior.evaluate(z)
    a, b = _group(full.groups, "state"), _group(interior.groups, "state")
    assert g_interior.size == interior.n_constraints == full.n_constraints - 4
    np.testing.assert_array_equal(g_interior[b.slice], g_full[a.slice][2:-2])
    np.testing.assert_array_equal(g_interior[: b.start], g_full[: a.start])
    np.testing.assert_array_equal(g_interior[b.start + b.size :], g_full[a.start + a.size :])
    assert interior.constraint_values(z)["state"].shape == (NODES - 2, 2)
    # the symbolic trace (CasADi path) has the same rows
    _, g_symbolic = interior.evaluate(ca.SX.sym("z", interior.layout.size))
    assert g_symbolic.numel() == interior.n_constraints


def test_conventional_values_are_the_interior_rows():
    full, interior = _transcriptions("conventional")
    z = np.array([2.0, 0.5, 1.0])
    _, g_full = full.values(z)
    _, g_interior = interior.values(z)
    a, b = _group(full.groups, "state"), _group(interior.groups, "state")
    assert g_interior.size == g_full.size - 4
    np.testing.assert_allclose(g_interior[b.slice], g_full[a.slice][2:-2], rtol=0, atol=0)


@pytest.mark.parametrize("backend", ["casadi", "scipy"])
def test_solve_reports_the_interior_rows(backend):
    problem = _problem(False)
    solution = dl.solve(problem, "tr", 21, backend=backend)
    reference = dl.solve(_problem(True), "tr", 21, backend=backend)
    assert solution.success, solution.message
    # the state group is slack: the same optimum with or without its end rows
    assert abs(solution.cost - reference.cost) <= 1e-6 * abs(reference.cost)
    assert solution.multipliers["state"].shape == (2 * 19,)
    assert reference.multipliers["state"].shape == (2 * 21,)
    assert 0.0 < solution.violation_times.get("state", 0.1) < problem.horizon


def test_resimulation_check_leaves_out_the_ends():
    """A group violated only at t = 0 (0 there, 0.01 elsewhere, against a lower bound 0.005) counts
    with its ends and not without them."""
    base = isolator_problem()
    for ends, violated in ((True, True), (False, False)):
        start = dl.PathConstraint("start", lambda r: 0.0 * r.q[0, :] + 0.01 * (r.t > 0), 0.005, np.inf, ends=ends)
        problem = base.replace(path_constraints=[start])
        check = check_design(problem, samples=5)
        assert (check.max_violation["start"] > 1e-3) == violated
        assert (check.worst_time["start"] == 0.0) == violated


def test_gait_clearance_rows_leave_out_the_ends():
    problem = step_problem()
    transcription = formulation_entry("hs")(problem, 21)
    group = _group(transcription.groups, "foot_clearance")
    assert group.size == 19
    np.testing.assert_array_equal(group.times, transcription.t[1:-1])
    assert _group(transcription.groups, "knee_flexion").size == 2 * 21


@pytest.mark.parametrize("value", ["no", 0, 1, None])
def test_a_non_bool_is_refused_naming_the_field(value):
    with pytest.raises(TypeError, match=r"path constraint 'd': ends must be True .* or False"):
        dl.PathConstraint("d", lambda r: r.q[0, :], -1.0, 1.0, ends=value)
