"""Reference answers of lesson 08 (sparsity and solvers) and its appendix 08a for :func:`dynopt_lite.course.check`.

Exercises 08.2 and 08.3 are checked in ``lessons/08_sparsity_and_solvers.ipynb``, 08.1 and 08.4 (the
solvers' internals) in its appendix ``lessons/08a_solver_internals.ipynb``.

Each ``@exercise`` turns its function into an :class:`~dynopt_lite.course.checker.Exercise`; the
registry of :mod:`dynopt_lite.course` reads :data:`EXERCISES` when an exercise of the lesson is
first checked.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from .. import api
from ..api import transcribe
from ..examples.oscillator import isolator_problem
from ..examples.suspension import suspension_problem
from ..nlp import NLP
from ..simulation import simulate
from . import grid
from .checker import exercise


@exercise(
    "08.1",
    "trust-constr's cost with gtol=1e-10 relative to IPOPT's, minus one (TR, 51 nodes, the lesson's start)",
    "pass gtol through dl.solve(..., 'scipy', 'trust-constr', gtol=1e-10); the gap shrinks but stays positive.",
    rtol=0.2,
)
def _ex_08_1():
    problem = isolator_problem()
    start = simulate(problem, problem.design_start(), rtol=1e-8, atol=1e-10)
    ipopt = api.solve(problem, "tr", 51, "casadi", "ipopt", initial_guess=start)
    tight = api.solve(problem, "tr", 51, "scipy", "trust-constr", initial_guess=start, gtol=1e-10)
    return tight.cost / ipopt.cost - 1


def _suspension_nlp(formulation: str, nodes: int):
    # counts on the pattern (colours, Hessian nonzeros), the same on any grid: the library's warning that
    # such a grid does not resolve the wheel hop is no part of the student's answer, so the reference keeps
    # it out of the student's notebook (the lesson's and the solutions' own cells declare it intended)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*too coarse for the fastest mode", category=UserWarning)
        transcription = transcribe(suspension_problem(), formulation, nodes)
    z = np.ones(transcription.layout.size)
    design = transcription.layout.blocks["design"]
    z[design.slice] = transcription.problem.design_start()
    return NLP(transcription, z, scaling=False)


@exercise(
    "08.2",
    "the number of Jacobian colours of the suspension's CD transcription at 41 nodes",
    "the widest row is a lower bound; greedy_colouring(nlp.jac_pattern) gives the library's count.",
)
def _ex_08_2():
    return int(_suspension_nlp("cd", 41).numeric().jacobian_unscaled.n_colours)


@exercise(
    "08.3",
    "the number of nonzeros of the full (symmetric) pattern of the Lagrangian Hessian "
    "(NLP.hess_pattern plus its transpose) of the suspension with CD on 11 points",
    "count the blocks of (q, qd, design) that a nonlinear term couples; a linear term adds nothing.",
)
def _ex_08_3():
    pattern = sp.csr_matrix(_suspension_nlp("cd", 11).hess_pattern, dtype=bool)
    return int((pattern + pattern.T).nnz)


@exercise(
    "08.4",
    "the cost (N) of the library's SQP (solver='sqp') on the isolator, TR on the lesson's SQP grid, "
    "with second_order_correction=False",
    "pass second_order_correction=False through dl.solve(..., solver='sqp'); compare with IPOPT's cost.",
    rtol=1e-4,
)
def _ex_08_4():
    return api.solve(isolator_problem(), "tr", grid(51, 31), solver="sqp", second_order_correction=False).cost


EXERCISES = (
    _ex_08_1,
    _ex_08_2,
    _ex_08_3,
    _ex_08_4,
)
