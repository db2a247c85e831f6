"""Reference answers of lesson 03 (optimality conditions) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np

from .. import api
from ..examples.oscillator import isolator_problem
from ..multipliers import multiplier_sum
from ..nlp import NLP
from .checker import exercise
from .shared import isolator_solution


@exercise(
    "03.1",
    "dJ*/dd (N/m), the change of the optimal peak force per metre of initial displacement d at d = 0, TR at 101 nodes",
    "either difference two optima re-solved at d = +-1e-3 m, or read it off one solve: the sensitivity "
    "theorem links it to the multiplier of the initial_state group's first row (mind the sign).",
    rtol=0.02,
)
def _ex_03_1():
    return float(-isolator_solution("tr", 101).multipliers["initial_state"][0])


@exercise(
    "03.2",
    "the multiplier nu_k of the stiffness's upper bound (N per N/m) when k_max is 0.8 times the optimal k, TR at "
    "101 nodes",
    "narrow the bound with dataclasses.replace on problem.design; the multiplier is in "
    "solution.multipliers['bounds:design'] and equals -dJ*/dk_max.",
    rtol=0.02,
)
def _ex_03_2():
    problem = isolator_problem()
    k_max = 0.8 * isolator_solution("tr", 101).design["k"]
    design = [
        replace(variable, upper=k_max, start=(variable.lower + k_max) / 2) if variable.name == "k" else variable
        for variable in problem.design
    ]
    bounded = api.solve(problem.replace(design=design), "tr", 101)
    return float(bounded.multipliers["bounds:design"][[v.name for v in design].index("k")])


@exercise(
    "03.3",
    "{'tr': (price of rattle space on 51, 101, 201 nodes), 'conventional': (...)}, N/m",
    "multiplier_sum(solution, 'displacement') of each of the six solves, in the order of the grids.",
    rtol=1e-3,
)
def _ex_03_3():
    return {
        name: tuple(multiplier_sum(isolator_solution(name, n), "displacement") for n in (51, 101, 201))
        for name in ("tr", "conventional")
    }


@cache
def _isolator_nlp(formulation: str, nodes: int) -> NLP:
    transcription = api.transcribe(isolator_problem(), formulation, nodes)
    return NLP(transcription, transcription.layout.pack({}), scaling=False)


def _kkt_inputs(rng):
    # a random point, random multipliers: the grid of the lesson's TR NLP varies too
    nlp = _isolator_nlp("tr", int(rng.choice([11, 21])))
    z = rng.normal(size=nlp.n_z)
    return nlp, z, rng.normal(size=nlp.transcription.n_constraints), rng.normal(size=nlp.n_z)


@exercise(
    "03.4",
    "your function stationarity(nlp, z, mu, nu) -> the gradient of the Lagrangian in z (length n_z), for an "
    "unscaled NLP as in section 1, mu one multiplier per constraint row, nu one per variable",
    "the rows of nlp.numeric().jacobian_unscaled(z) are the cost's terms, then the constraints: sum the first "
    "nlp.n_f rows for the cost gradient, and mind that the constraint rows are weighted by mu.",
    rtol=1e-10,
    atol=1e-10,
    inputs=_kkt_inputs,
)
def _ex_03_4():
    def library_rows(nlp, z, mu, nu):
        stacked = nlp.numeric().jacobian_unscaled(z).tocsr()
        return np.asarray(stacked[: nlp.n_f].sum(axis=0)).ravel() + stacked[nlp.n_f :].T @ mu + nu

    return library_rows


EXERCISES = (
    _ex_03_1,
    _ex_03_2,
    _ex_03_3,
    _ex_03_4,
)
