"""Reference answers of lesson 11 (gait) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .. import api
from ..examples.gait import admissibility, double_support, initial_guess, resimulation_check, step_problem
from ..guesses import time_scaled_guess
from . import grid
from .checker import exercise


@cache
def _gait_solution(formulation: str = "hs"):
    problem = step_problem()
    return api.solve(
        problem,
        formulation,
        grid(81, 51),
        initial_guess=initial_guess(problem),
        formulation_options={"accelerations": "variables"},
    )


@exercise(
    "11.1",
    "the fraction of the kinetic energy lost at the heel strike of the lesson's optimum",
    "kinetic energy = total energy minus that at rest, before (old stance foot) and after (new stance foot).",
    rtol=1e-3,
)
def _ex_11_1():
    solution = _gait_solution()
    model = solution.problem.model
    qT, qdT = solution.q[:, -1:], solution.qd[:, -1:]
    q_next, qd_next, _ = (np.asarray(v) for v in model.heel_strike(qT, qdT))

    def kinetic(q, qd):
        return model.total_energy(q, qd)[0] - model.total_energy(q, 0 * qd)[0]

    return float(1 - kinetic(q_next, qd_next) / kinetic(qT, qdT))


@exercise(
    "11.2",
    "the re-simulated landing error (cm) of the TR step on the lesson's grid",
    "examples.gait.resimulation_check(solution)['landing_distance'] is in metres.",
    rtol=0.05,
)
def _ex_11_2():
    return 100 * resimulation_check(_gait_solution("tr"))["landing_distance"]


@cache
def _faster_step(speed: float, constrained: bool = False):
    # exercise 3's solves: warm started from the lesson's optimum (free) or from the free optimum (constrained)
    problem = step_problem(speed=speed, admissibility_constraints=constrained)
    start = _faster_step(speed) if constrained else _gait_solution()
    return api.solve(
        problem,
        "hs",
        grid(81, 51),
        initial_guess=time_scaled_guess(start, problem),
        formulation_options={"accelerations": "variables"},
        **{"ipopt.mu_init": 1e-4},
    )


def _failed_checks(solution):
    return [name for name, ok in admissibility(solution)["checks"].items() if not ok]


@exercise(
    "11.3",
    "{'failed': {1.4: [...], 1.5: [...], 1.6: [...]} (the names of the admissibility checks each free optimum "
    "fails, in the order of admissibility(...)['checks']), 'admissible_with_constraints': {1.5: bool, 1.6: bool} "
    "(admissibility(...)['admissible'] of the constrained optima), 'froude': v^2 / (g L) at 1.6 m/s, L the leg "
    "length (shank + thigh)}",
    "solve each speed warm started with time_scaled_guess (the constrained ones from the free optimum at the "
    "same speed, ipopt.mu_init = 1e-4 for all); the model's parameters hold l_leg, l_thigh and g.",
    rtol=1e-3,
)
def _ex_11_3():
    p = step_problem().model.parameters
    return {
        "failed": {speed: _failed_checks(_faster_step(speed)) for speed in (1.4, 1.5, 1.6)},
        "admissible_with_constraints": {
            speed: bool(admissibility(_faster_step(speed, True))["admissible"]) for speed in (1.5, 1.6)
        },
        "froude": 1.6**2 / (p["g"] * (p["l_leg"] + p["l_thigh"])),
    }


def _impact_inputs(rng):
    # a heel-strike posture (both feet down, step length 0.3 to 0.9 m, random trunk lean), random velocities
    q = double_support(step_problem().model, float(rng.uniform(0.3, 0.9)))
    q[2] = rng.uniform(-0.3, 0.3)
    return q, rng.uniform(-3.0, 3.0, 5)


@exercise(
    "11.4",
    "your function impact_map(q, qd_minus) -> (q_plus, qd_plus), each of length 5, in the new labelling, for "
    "a heel-strike posture q (5,) and the velocities qd_minus (5,) just before it",
    "assemble section 3's block system from the pinned model: M from mass_matrix; J's angular columns are "
    "swing_foot_velocity at unit link velocities; the coupling G of M_f = [[m I, G], [G^T, M]] holds the "
    "body's momentum per unit link velocity (Newton: stance_ground_force at qd = 0 minus its value at rest); "
    "after solving, swap the legs' roles.",
    rtol=1e-9,
    atol=1e-10,
    inputs=_impact_inputs,
)
def _ex_11_4():
    problem = step_problem()
    rows = next(bc for bc in problem.all_boundary_conditions if bc.name == "periodicity")

    def library_rows(q, qd_minus):
        # the periodicity rows (q(0), qd(0)) - heel_strike(q(T), qd(T)) with a zero initial state
        zero = np.zeros(5)
        return -np.ravel(rows.fn(zero, zero, q, qd_minus, problem.model.parameters))

    return library_rows


EXERCISES = (
    _ex_11_1,
    _ex_11_2,
    _ex_11_3,
    _ex_11_4,
)
