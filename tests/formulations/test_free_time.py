"""Free final time: minimum-time problems with known optima, in every simultaneous formulation.

* The rest-to-rest double integrator x'' = u, |u| <= 1, x: 0 -> 1, minimum T: bang-bang, T* = 2.
* The brachistochrone from (0, 0) to (1, -0.65) m: the bead of :mod:`dynopt_lite.examples.brachistochrone`
  (arc length s, the wire's angle theta the control, the position x, y first-order states), minimum T.
  Reference: the cycloid x = R (phi - sin phi), y = -R (1 - cos phi) through the end point (phi_f by
  root-finding, computed here independently of the library), T* = phi_f sqrt(R / g).
"""

import numpy as np
import pytest
from scipy.optimize import brentq

import dynopt_lite as dl
from dynopt_lite.examples.brachistochrone import END, GRAVITY, brachistochrone_problem, straight_line_guess
from dynopt_lite.examples.double_integrator import minimum_time_problem
from dynopt_lite.models.oscillator import Oscillator

FORMULATIONS = ("tr", "hs", "cd", "newmark", "hermite", "spline")
GRIDS = (11, 21, 41, 81)


def minimum_time_double_integrator(horizon=None, cost=None):
    problem = minimum_time_problem(horizon)
    return problem if cost is None else problem.replace(cost=cost)


def cycloid():
    """(T*, R) of the cycloid from the origin through END."""
    x, y = END
    phi = brentq(lambda f: (f - np.sin(f)) / (1 - np.cos(f)) - x / -y, 1e-6, 2 * np.pi - 1e-6)
    R = -y / (1 - np.cos(phi))
    assert R * (phi - np.sin(phi)) == pytest.approx(x, abs=1e-12)
    return phi * np.sqrt(R / GRAVITY), R


def orders(errors):
    errors = np.asarray(errors)
    return np.log2(errors[:-1] / errors[1:])


def horizons(problem, formulation, backend="casadi", grids=GRIDS, **kwargs):
    out = []
    for nodes in grids:
        solution = dl.solve(problem, formulation, nodes, backend, **kwargs)
        assert solution.success, (formulation, nodes, solution.message)
        assert solution.t[-1] == solution.stats["horizon_s"]
        out.append(solution)
    return out


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_minimum_time_double_integrator_converges_to_two(formulation):
    solutions = horizons(minimum_time_double_integrator(), formulation)
    errors = [abs(s.stats["horizon_s"] - 2.0) for s in solutions]
    rates = orders(errors)
    print(f"\n{formulation}: |T - 2| on {GRIDS}: {errors}; observed orders {np.round(rates, 2)}")
    for k, rate in enumerate(rates):
        if errors[k + 1] > 1e-8:
            assert rate >= 1.8, (errors, rates)
    at_41 = errors[GRIDS.index(41)]
    assert at_41 < (1e-6 if formulation in ("hs", "cd") else 5e-3)
    # transversality: the Hamiltonian at T is -1 (cost = T, bounds of T inactive)
    assert solutions[-1].stats["horizon_hamiltonian"] == pytest.approx(-1.0, abs=1e-6)
    # the solution is in seconds and in the states' own units
    finest = solutions[-1]
    assert finest.q[0, -1] == pytest.approx(1.0, abs=1e-9) and finest.qd[0, -1] == pytest.approx(0.0, abs=1e-9)
    assert np.max(np.abs(finest.u)) <= 1.0 + 1e-9


def test_cycloid_reference():
    T, R = cycloid()
    # the time along the curve by quadrature of ds / v (v = sqrt(-2 g y), energy), independently of
    # the closed form
    phi = np.linspace(0.0, T / np.sqrt(R / GRAVITY), 400001)
    x, y = R * (phi - np.sin(phi)), -R * (1 - np.cos(phi))
    arc = np.hypot(np.diff(x), np.diff(y))
    speed = np.sqrt(-2 * GRAVITY * (y[:-1] + y[1:]) / 2)
    assert np.sum(arc / speed) == pytest.approx(T, rel=1e-5)
    assert (x[-1], y[-1]) == pytest.approx(END, abs=1e-12)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_brachistochrone_matches_the_cycloid(formulation):
    reference, R = cycloid()
    grids = (11, 21, 41, 81)
    problem = brachistochrone_problem()
    solutions = horizons(problem, formulation, grids=grids, initial_guess=straight_line_guess(problem))
    errors = [abs(s.stats["horizon_s"] - reference) for s in solutions]
    print(f"\n{formulation}: brachistochrone |T - T*| on {grids}: {errors}; orders {np.round(orders(errors), 2)}")
    assert errors[-1] < (1e-6 if formulation == "hs" else 1e-3)
    finest = solutions[-1]
    assert finest.x[:, -1] == pytest.approx(END, abs=1e-8)
    # the path is the cycloid: phi = sqrt(g / R) t, x = R (phi - sin phi), y = -R (1 - cos phi)
    phi = np.sqrt(GRAVITY / R) * finest.t
    assert np.max(np.abs(finest.x - R * np.array([phi - np.sin(phi), np.cos(phi) - 1]))) < 1e-3


def time_and_effort():
    """J = T + integral u^2 dt (no force bounds): the fixed-T optimum of the integral is 12 / T^3, so
    dJ/dT = 1 - 36 / T^4 = 0 at T* = sqrt(6) s, and the Hamiltonian at T is -36 / T*^4 = -1."""
    problem = minimum_time_double_integrator(cost=dl.Cost(time=1.0, integral=lambda r: r.u[0, :] ** 2))
    return problem.replace(force_bounds=None)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_time_and_effort_agree_across_backends(formulation):
    casadi, scipy = (dl.solve(time_and_effort(), formulation, 21, backend) for backend in ("casadi", "scipy"))
    assert casadi.success and scipy.success
    T_casadi, T_scipy = casadi.stats["horizon_s"], scipy.stats["horizon_s"]
    assert T_scipy == pytest.approx(T_casadi, abs=1e-6)
    assert casadi.cost == pytest.approx(scipy.cost, rel=1e-9)
    exact = formulation in ("hs", "hermite")  # the cubic optimum lies in their spaces
    assert T_casadi == pytest.approx(np.sqrt(6.0), abs=1e-9 if exact else 1e-2)
    for solution in (casadi, scipy):
        assert solution.stats["horizon_hamiltonian"] == pytest.approx(-1.0, abs=1e-5)


def test_fractions_grid_and_verification():
    """A free horizon's grid as fractions of T: the solution's times are T* times them, and the
    re-simulation of the optimal forces over [0, T*] verifies."""
    fractions = np.concatenate([np.linspace(0.0, 0.5, 16), np.linspace(0.5, 1.0, 9)[1:]])
    solution = dl.solve(time_and_effort(), "hs", fractions)
    assert solution.success
    T = solution.stats["horizon_s"]
    assert T == pytest.approx(np.sqrt(6.0), abs=1e-9)
    assert solution.t == pytest.approx(T * fractions, abs=1e-14)
    assert solution.problem.horizon == T and solution.problem.free_horizon is None
    check = solution.verify()
    assert check.verified, check.reason


def test_fixed_horizon_at_the_optimum_is_the_same_discrete_problem():
    """Holding T at the free optimum T* gives back the same discrete optimum (same cost and states)."""
    free = dl.solve(time_and_effort(), "tr", 21)
    fixed = dl.solve(time_and_effort().at_horizon(free.stats["horizon_s"]), "tr", 21)
    assert fixed.cost == pytest.approx(free.cost, rel=1e-9)
    assert np.max(np.abs(fixed.q - free.q)) < 1e-8


def test_free_horizon_options_and_refusals():
    problem = dl.Problem(Oscillator(), (0.5, 1.0, 2.0))
    assert problem.free_horizon == dl.FreeHorizon(0.5, 2.0, 1.0) and problem.horizon == 1.0
    assert problem.replace(name="again").free_horizon is not None
    assert dl.FreeHorizon(1.0, 3.0).start == 2.0
    with pytest.raises(ValueError, match="give a start"):
        dl.FreeHorizon(1.0, np.inf)


def _cli_json(*argv):
    import contextlib
    import io
    import json

    from dynopt_lite.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(list(argv))
    return code, json.loads(out.getvalue())


@pytest.mark.slow
def test_gait_free_step_costs_no_more_than_the_fixed_step():
    """``dynopt-lite solve gait --formulation hs --step free --json``: solved and verified, the step
    inside its bounds, the cost (effort per distance times the benchmark step) at most the fixed step's."""
    from dynopt_lite.examples.gait import FREE_STEP_BOUNDS, SPEED

    code, free = _cli_json("solve", "gait", "--formulation", "hs", "--step", "free", "--json")
    assert code == 0 and free["success"] and free["verified"] is True, free["verification_reason"]
    assert free["parameters"]["step_length"] == "free"
    _, fixed = _cli_json("solve", "gait", "--formulation", "hs", "--json")
    assert fixed["success"]
    assert free["cost"] <= fixed["cost"]
    step = free["verification"]["final_foot_position"][0]
    assert FREE_STEP_BOUNDS[0] <= step <= FREE_STEP_BOUNDS[1]
    print(
        f"\ngait at {SPEED} m/s: free step {step:.4f} m, cost {free['cost']:.2f}; fixed step cost {fixed['cost']:.2f}"
    )


@pytest.mark.parametrize("formulation", ("tr", "hs", "cd"))
def test_simulation_holds_a_free_horizon_at_its_start(formulation):
    """Simulation by optimization of a free-horizon problem holds T at its start, and the model's
    time-dependent load sees t = T s: the same motion as with the fixed horizon."""
    model = Oscillator()
    assert model.parameters["F0"] != 0.0  # a harmonic load in t
    free = dl.simulate_formulation(dl.Problem(model, (0.5, 1.0, 2.0), initial_state=([1.0], [0.0])), formulation, 21)
    fixed = dl.simulate_formulation(dl.Problem(model, 1.0, initial_state=([1.0], [0.0])), formulation, 21)
    assert free.success and fixed.success
    assert free.t == pytest.approx(fixed.t, abs=1e-15)
    assert np.max(np.abs(free.q - fixed.q)) < 1e-10


def test_a_solution_starts_a_free_horizon_at_its_final_time():
    """A Solution as initial guess starts T at its final time (the trajectory read at T s), whether it
    solved the free problem or a fixed one."""
    problem = time_and_effort()
    first = dl.solve(problem, "hs", 21)
    again = dl.solve(problem, "hs", 21, initial_guess=first)
    assert again.success and again.stats["horizon_s"] == pytest.approx(first.stats["horizon_s"], abs=1e-9)
    fixed = dl.solve(problem.at_horizon(2.2), "hs", 21)
    from_fixed = dl.solve(problem, "hs", 21, initial_guess=fixed)
    assert from_fixed.success and from_fixed.stats["horizon_s"] == pytest.approx(np.sqrt(6.0), abs=1e-9)


def test_mesh_refinement_keeps_the_horizon_free():
    """``mesh_tolerance`` on a free horizon: the refined grid's last solve frees T again, closer to T*."""
    coarse = dl.solve(time_and_effort(), "tr", 11)
    refined = dl.solve(time_and_effort(), "tr", 11, mesh_tolerance=1e-4)
    assert refined.success and refined.refinement is not None and refined.nodes > coarse.nodes
    assert "horizon_s" in refined.stats
    error = abs(refined.stats["horizon_s"] - np.sqrt(6.0))
    assert error < abs(coarse.stats["horizon_s"] - np.sqrt(6.0)) / 4
