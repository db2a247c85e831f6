"""Reference answers of lesson 04 (first-order collocation) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

from ..api import transcribe
from ..examples.oscillator import simulation_problem
from ..nlp import NLP
from .checker import exercise
from .shared import nodal_error, order


@exercise(
    "04.1",
    "(order of TR's velocity error, order of HS's velocity error) between 201 and 401 nodes",
    "log2 of the ratio of the errors of qd at the grid points on two grids that halve h.",
    atol=0.15,
)
def _ex_04_1():
    return (order("tr", 201, 401, which=1), order("hs", 201, 401, which=1))


@exercise(
    "04.2",
    "the number of nodes TR needs to match the error of HS at 51 nodes",
    "fit C in e = C h^2 on TR at 101 nodes, solve C h^2 = e_HS(51) for h, nodes = T / h + 1.",
    rtol=0.05,
)
def _ex_04_2():
    horizon = simulation_problem().horizon
    constant = nodal_error("tr", 101) / (horizon / 100) ** 2
    return int(np.ceil(horizon / np.sqrt(nodal_error("hs", 51) / constant))) + 1


@exercise(
    "04.3",
    "the number of constraint-Jacobian nonzeros of TR with accelerations as variables at 101 nodes",
    "count the unknowns each row touches: both defects, the residual at every node, the initial conditions.",
)
def _ex_04_3():
    transcription = transcribe(simulation_problem(), "tr", 101, accelerations="variables")
    return int(NLP(transcription, transcription.layout.pack({}), scaling=False).constraint_jacobian_pattern().nnz)


def _tr_inputs(rng):
    # a grid of 15 to 30 points on the oscillator's horizon and random nodal q, qd, qdd (1 DOF)
    nodes = int(rng.integers(15, 31))
    t = np.linspace(0.0, simulation_problem().horizon, nodes)
    return (t, *rng.normal(size=(3, nodes)))


@exercise(
    "04.4",
    "your function tr_defects(t, q, qd, qdd) -> (defect_q, defect_qd), each of length N, for nodal values "
    "of one DOF on the grid t",
    "one row per interval k: the change of the state over the interval minus h/2 times the sum of its "
    "derivatives at the two ends.",
    rtol=1e-10,
    atol=1e-12,
    inputs=_tr_inputs,
)
def _ex_04_4():
    def library_rows(t, q, qd, qdd):
        # the library's TR defect rows (accelerations as variables) at the point z holding q, qd, qdd
        transcription = transcribe(simulation_problem(), "tr", len(t), accelerations="variables")
        z = transcription.layout.pack({"q": q[None], "qd": qd[None], "qdd": qdd[None]})
        rows = {name: values for name, values, _ in transcription.defects(z, transcription.design_values(z))}
        return np.concatenate([np.ravel(rows["defect_q"]), np.ravel(rows["defect_qd"])])

    return library_rows


EXERCISES = (
    _ex_04_1,
    _ex_04_2,
    _ex_04_3,
    _ex_04_4,
)
