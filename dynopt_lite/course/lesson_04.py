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


EXERCISES = (
    _ex_04_1,
    _ex_04_2,
    _ex_04_3,
)
