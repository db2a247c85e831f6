"""Reference answers of lesson 06 (second-order formulations I) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from ..api import simulate_formulation, transcribe
from ..examples.oscillator import isolator_problem, simulation_problem
from .checker import exercise
from .shared import nodal_error, order


@exercise(
    "06.1",
    "(measured order of Newmark with beta = 1/6, gamma = 1/2 between 201 and 401 nodes, "
    "its error at 401 nodes divided by average acceleration's)",
    "gamma decides the order; beta changes the error constant. Measure both errors against the closed form.",
    rtol=0.05,
)
def _ex_06_1():
    linear = nodal_error("newmark", 401, beta=1 / 6, gamma=0.5)
    return (order("newmark", 201, 401, beta=1 / 6, gamma=0.5), linear / nodal_error("newmark", 401))


@exercise(
    "06.2",
    "q at the last node (m) of your explicit central-difference march on 101 nodes",
    "start from q_-1 = q_0 - h qd_0 + h^2 qdd_0 / 2 and solve each equation of motion for q_(j+1).",
    rtol=1e-9,
    atol=1e-12,
)
def _ex_06_2():
    return float(simulate_formulation(simulation_problem(), "cd", 101).q[0, -1])


@exercise(
    "06.3",
    "the name of the formulation (cd, newmark, tr or hs) with the fewest variables at 101 nodes",
    "count the unknowns per node of each formulation; the fictitious nodes add two.",
)
def _ex_06_3():
    problem = isolator_problem()
    sizes = {name: transcribe(problem, name, 101).layout.size for name in ("cd", "newmark", "tr", "hs")}
    return min(sizes, key=sizes.get)


EXERCISES = (
    _ex_06_1,
    _ex_06_2,
    _ex_06_3,
)
