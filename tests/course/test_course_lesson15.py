"""Lesson 15's self-checks (free final time and first-order states) and its brachistochrone example.

* 15.1 and 15.2 check a student's function against the library's own rules for first-order states on
  random non-uniform grids: a right hand-written rule passes, a value, a function wrong by a factor and
  one that raises do not; the library rows the check uses are those of a real transcription.
* 15.3, the optimal final time of w T + integral u^2 dt, is T* = (36 / w)^(1/4) (the transversality
  condition with J(T) = 12 / T^3).
* ``dynopt_lite.examples.brachistochrone`` reaches the cycloid's time (computed here).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

import dynopt_lite as dl
from dynopt_lite import course
from dynopt_lite.course import lesson_15
from dynopt_lite.examples.brachistochrone import END, GRAVITY, brachistochrone_problem, straight_line_guess
from dynopt_lite.formulations import formulation_entry
from dynopt_lite.models.activation import ForceActivation
from dynopt_lite.models.oscillator import Oscillator


def trapezoid_defects(t, x, g):
    h = np.diff(t)
    return x[:, 1:] - x[:, :-1] - h / 2 * (g[:, :-1] + g[:, 1:])


def hermite_simpson_defects(t, x, x_mid, g, g_mid):
    h = np.diff(t)
    midpoint = x_mid - (x[:, :-1] + x[:, 1:]) / 2 - h / 8 * (g[:, :-1] - g[:, 1:])
    return np.stack([midpoint, x[:, 1:] - x[:, :-1] - h / 6 * (g[:, :-1] + 4 * g_mid + g[:, 1:])])


WRITTEN = {"15.1": trapezoid_defects, "15.2": hermite_simpson_defects}


@pytest.mark.parametrize("name", sorted(WRITTEN))
def test_a_right_function_passes_and_wrong_ones_do_not(name):
    entry = course.REGISTRY.lookup(name)
    assert course.check(name, WRITTEN[name])
    arguments = entry.inputs(np.random.default_rng(1))
    value = WRITTEN[name](*arguments)
    assert not course.check(name, value)  # a value in place of the function
    assert not course.check(name, lambda *args: value)  # right at one draw, wrong at the others
    assert not course.check(name, lambda *args: 1.01 * WRITTEN[name](*args))
    assert "raised" in course.check(name, lambda *args: 1 / 0).message
    hint = course.check(name, lambda *args: 1.01 * WRITTEN[name](*args)).message
    assert entry.hint in hint


def test_a_uniform_step_in_place_of_each_interval_width_is_wrong():
    def uniform(t, x, g):  # the mean width for every interval: right only on uniform grids
        h = (t[-1] - t[0]) / (len(t) - 1)
        return x[:, 1:] - x[:, :-1] - h / 2 * (g[:, :-1] + g[:, 1:])

    assert not course.check("15.1", uniform)


@pytest.mark.parametrize(
    "formulation, groups", [("tr", ("state_trapezoid",)), ("hs", ("state_midpoint", "state_simpson"))]
)
def test_the_checks_rows_are_a_real_transcriptions_rows(formulation, groups):
    """The rows the check compares with are the rows a formulation imposes: an activated oscillator's
    transcription on a non-uniform grid, at a random point."""
    problem = dl.Problem(ForceActivation(Oscillator(actuated=True), 0.1), 1.0, initial_state=([0.1], [0.0], [0.2]))
    t = np.array([0.0, 0.1, 0.35, 0.4, 0.8, 1.0])
    transcription = formulation_entry(formulation)(problem, t)
    z = np.random.default_rng(2).standard_normal(transcription.layout.size)
    p = transcription.design_values(z)
    rows = {name: vec for name, vec, _ in transcription.defects(z, p)}
    view = transcription.layout.view
    x = view(z, "x")
    q, qd, _, u = transcription.node_values(z, p)
    g = problem.model.state_derivative(t, q, qd, x, u, p)
    if formulation == "tr":
        expected = lesson_15.library_trapezoid(t, x, g)
        np.testing.assert_allclose(expected, np.reshape(rows["state_trapezoid"], (-1, 1)).T, atol=1e-14)
        np.testing.assert_allclose(expected, trapezoid_defects(t, x, g), atol=1e-14)
    else:
        x_mid, u_mid = view(z, "x_mid"), view(z, "u_mid")
        g_mid = problem.model.state_derivative(None, None, None, x_mid, u_mid, p)
        expected = lesson_15.library_hermite_simpson(t, x, x_mid, g, g_mid)
        for k, group in enumerate(groups):
            np.testing.assert_allclose(expected[k], np.reshape(rows[group], (-1, 1)).T, atol=1e-14)


def test_15_3_is_the_transversality_optimum():
    T_star = (36 / lesson_15.TIME_WEIGHT) ** 0.25
    assert course.reference_answer("15.3") == pytest.approx(T_star, abs=1e-8)
    assert course.check("15.3", T_star)
    wrong = course.check("15.3", 2.0)
    assert not wrong and f"{T_star:.3g}" not in wrong.message


def cycloid_time(end=END, gravity=GRAVITY):
    x, y = end
    phi = brentq(lambda f: (f - np.sin(f)) / (1 - np.cos(f)) - x / -y, 1e-6, 2 * np.pi - 1e-6)
    return phi * np.sqrt(-y / (1 - np.cos(phi)) / gravity)


def test_the_brachistochrone_example_reaches_the_cycloid():
    problem = brachistochrone_problem()
    solution = dl.solve(problem, "hs", 21, initial_guess=straight_line_guess(problem))
    assert solution.success, solution.message
    assert solution.stats["horizon_s"] == pytest.approx(cycloid_time(), abs=1e-6)
    assert solution.stats["horizon_hamiltonian"] == pytest.approx(-1.0, abs=1e-6)
    assert solution.x[:, -1] == pytest.approx(END, abs=1e-8)
    assert solution.verify().verified


@pytest.mark.parametrize("end", [(1.0, 0.5), (-1.0, -0.5), (1.0, 0.0), (np.nan, -1.0), (1.0,)])
def test_the_brachistochrone_refuses_an_end_point_not_below_and_ahead(end):
    with pytest.raises(ValueError, match="end must be a point"):
        brachistochrone_problem(end)
