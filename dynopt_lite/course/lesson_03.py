"""Reference answers of lesson 03 (optimality conditions) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from dataclasses import replace

from .. import api
from ..examples.oscillator import isolator_problem
from ..multipliers import multiplier_sum
from .checker import exercise
from .shared import isolator_solution


@exercise(
    "03.1",
    "dJ*/dd (N/m), the change of the optimal peak force per metre of initial displacement d at d = 0, HS at 101 nodes",
    "either difference two optima re-solved at d = +-1e-3 m, or read it off one solve: the sensitivity "
    "theorem links it to the multiplier of the initial_state group's first row (mind the sign).",
    rtol=0.02,
)
def _ex_03_1():
    return float(-isolator_solution("hs", 101).multipliers["initial_state"][0])


@exercise(
    "03.2",
    "the multiplier nu_k of the stiffness's upper bound (N per N/m) when k_max is 0.8 times the optimal k, HS at "
    "101 nodes",
    "narrow the bound with dataclasses.replace on problem.design; the multiplier is in "
    "solution.multipliers['bounds:design'] and equals -dJ*/dk_max.",
    rtol=0.02,
)
def _ex_03_2():
    problem = isolator_problem()
    k_max = 0.8 * isolator_solution("hs", 101).design["k"]
    design = [
        replace(variable, upper=k_max, start=(variable.lower + k_max) / 2) if variable.name == "k" else variable
        for variable in problem.design
    ]
    bounded = api.solve(problem.replace(design=design), "hs", 101)
    return float(bounded.multipliers["bounds:design"][[v.name for v in design].index("k")])


@exercise(
    "03.3",
    "(price of rattle space of TR, of HS, of CD), N/m, each on 101 nodes",
    "multiplier_sum(solution, 'displacement') of each solve; the three agree to a few per cent.",
    rtol=1e-3,
)
def _ex_03_3():
    return tuple(multiplier_sum(isolator_solution(name, 101), "displacement") for name in ("tr", "hs", "cd"))


EXERCISES = (
    _ex_03_1,
    _ex_03_2,
    _ex_03_3,
)
