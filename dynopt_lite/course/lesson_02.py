"""Reference answers of lesson 02 (the conventional formulation) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

from ..api import solve
from ..examples.oscillator import isolator_problem
from ..formulations.conventional import design_gradients
from .checker import exercise
from .shared import isolator_solution


@exercise(
    "02.1",
    "log10 of the best relative step delta of the central differences (an integer, e.g. -3)",
    "plot the error against delta on log axes: the minimum sits where truncation (slope 2) meets "
    "round-off (slope -1), near the cube root of the machine epsilon.",
    atol=1.0,
)
def _ex_02_1():
    problem = isolator_problem()

    def stacked(result):
        return np.vstack([result.cost_gradient, result.constraint_jacobian])

    reference = stacked(design_gradients(problem, nodes=101, method="direct"))
    steps = 10.0 ** -np.arange(1, 13)
    errors = [
        np.linalg.norm(stacked(design_gradients(problem, nodes=101, method="fd", fd_step=step)) - reference)
        for step in steps
    ]
    return float(np.log10(steps[int(np.argmin(errors))]))


@exercise(
    "02.2",
    "(variables of the nested problem, variables of TR, Newmark simulations of the nested SLSQP "
    "solve with direct gradients) at 101 nodes",
    "the nested optimizer sees the design and beta only; TR adds q and qd at every node; "
    "solution.stats['simulations'] counts the integrations.",
)
def _ex_02_2():
    problem = isolator_problem()
    nested = solve(
        problem, "conventional", nodes=101, backend="scipy", solver="slsqp", formulation_options={"gradient": "direct"}
    )
    return (
        nested.stats["n_variables"],
        isolator_solution("tr", 101).stats["n_variables"],
        nested.stats["simulations"],
    )


EXERCISES = (
    _ex_02_1,
    _ex_02_2,
)
