"""Reference answers of lesson 00 (start here) for :func:`dynopt_lite.course.check`.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

from .checker import exercise
from .shared import isolator_solution


@exercise(
    "00.1",
    "(n_variables, n_equality, n_inequality) of the TR solve at 51 nodes",
    "q and qd at every node, the two design variables and beta; the defects are two per interval, "
    "plus the initial conditions; count the inequality rows per node (one for |q|, two for the peak).",
)
def _ex_00_1():
    stats = isolator_solution("tr", 51).stats
    return (stats["n_variables"], stats["n_equality"], stats["n_inequality"])


@exercise(
    "00.2",
    "the ratio of trust-constr's iterations to IPOPT's on the TR solve at 51 nodes",
    "read solution.stats['iterations'] of both solves (the same problem, grid and start).",
    rtol=0.1,
)
def _ex_00_2():
    scipy_solution = isolator_solution("tr", 51, backend="scipy")
    return scipy_solution.stats["iterations"] / isolator_solution("tr", 51).stats["iterations"]


@exercise(
    "00.3",
    "the optimal cost (N) of the HS solve at 101 nodes, warm-started from the TR solution",
    "a warm start changes the iterations, not the optimum: compare with the cold HS solve.",
    rtol=1e-6,
)
def _ex_00_3():
    return isolator_solution("hs", 101).cost


EXERCISES = (
    _ex_00_1,
    _ex_00_2,
    _ex_00_3,
)
