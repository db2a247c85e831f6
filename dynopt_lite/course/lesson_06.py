"""Reference answers of lesson 06 (second-order formulations I) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import numpy as np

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
    "(variables of CD, of Newmark, of TR, of HS) of the isolator design at 101 nodes, integers",
    "count the unknowns per node of each formulation (HS adds one set per interval midpoint, CD's fictitious "
    "nodes add two), then the design variables and the peak variable beta.",
)
def _ex_06_3():
    problem = isolator_problem()
    return tuple(transcribe(problem, name, 101).layout.size for name in ("cd", "newmark", "tr", "hs"))


def _cd_inputs(rng):
    # a grid of 15 to 30 points, random displacements at its N + 3 CD nodes, the oscillator's parameters
    problem = simulation_problem()
    nodes = int(rng.integers(15, 31))
    t = np.linspace(0.0, problem.horizon, nodes)
    return t, rng.normal(size=nodes + 2), problem.parameters(problem.design_start())


@exercise(
    "06.4",
    "your function cd_defects(t, Q, p) -> the N + 1 residuals R(t_j, q_j, qd_j, qdd_j) of the oscillator "
    "(model.residual with parameters p), Q the displacements at t_{-1}, t_0, ..., t_N, t_{N+1}",
    "the grid point t_j sits between Q[j] and Q[j + 2]; central differences of first and second order there.",
    rtol=1e-10,
    atol=1e-12,
    inputs=_cd_inputs,
)
def _ex_06_4():
    def library_rows(t, Q, p):
        # the library's CD rows: the equations of motion at every grid point, at the z holding Q
        transcription = transcribe(simulation_problem(), "cd", len(t))
        z = transcription.layout.pack({"q": Q[None]})
        (_, rows, _), *_ = transcription.defects(z, transcription.design_values(z))
        return np.ravel(rows)

    return library_rows


EXERCISES = (
    _ex_06_1,
    _ex_06_2,
    _ex_06_3,
    _ex_06_4,
)
