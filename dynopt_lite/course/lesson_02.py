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
from ..formulations.sensitivity import ResidualPartials, adjoint_gradients, direct_sensitivities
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


def _partials(rng):
    # random residual partials at K nodes (n DOF, nb design variables), R_qdd well conditioned
    K, n, nb = int(rng.integers(3, 9)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    R_q, R_qd, R_b = rng.normal(size=(K, n, n)), rng.normal(size=(K, n, n)), rng.normal(size=(K, n, nb))
    R_qdd = rng.normal(scale=0.1, size=(K, n, n)) + np.eye(n)
    h, beta, gamma = float(rng.uniform(0.01, 0.1)), float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.5, 0.6))
    return R_q, R_qd, R_qdd, R_b, h, beta, gamma


def _adjoint_inputs(rng):
    R_q, R_qd, R_qdd, R_b, h, beta, gamma = _partials(rng)
    K, n, _ = R_b.shape
    m = int(rng.integers(1, 5))
    G_q, G_qd, G_qdd = rng.normal(size=(3, K, n, m))
    return R_q, R_qd, R_qdd, R_b, G_q, G_qd, G_qdd, h, beta, gamma


@exercise(
    "02.3",
    "your function direct(R_q, R_qd, R_qdd, R_b, h, beta, gamma) -> (dq, dqd, dqdd), each (K, n, nb): "
    "the direct-differentiation recursion of the Newmark response",
    "start with R_qdd,0 dqdd_0 = -R_b,0 (q_0, qd_0 fixed); each step: the Newmark predictors of dq, dqd from "
    "step k, then S = R_qdd + gamma h R_qd + beta h^2 R_q at k + 1 solves for dqdd, then the correctors.",
    rtol=1e-9,
    atol=1e-12,
    inputs=_partials,
)
def _ex_02_3():
    def library_recursion(R_q, R_qd, R_qdd, R_b, h, beta, gamma):
        partials = ResidualPartials(R_q, R_qd, R_qdd, R_b)
        return np.concatenate([np.ravel(x) for x in direct_sensitivities(partials, h, beta, gamma)])

    return library_recursion


@exercise(
    "02.4",
    "your function adjoint(R_q, R_qd, R_qdd, R_b, G_q, G_qd, G_qdd, h, beta, gamma) -> (m, nb): the implicit "
    "part of the m functions' gradients, sum_k (dpsi/dy_k)(dy_k/db), by the adjoint recursion",
    "run backwards: at node k solve S_k^T lambda_k = (the loads on qdd_k, plus beta h^2 and gamma h times those "
    "on q_k, qd_k for k >= 1), pass the predictor loads back to node k - 1; the result is -sum_k R_b,k^T lambda_k.",
    rtol=1e-9,
    atol=1e-12,
    inputs=_adjoint_inputs,
)
def _ex_02_4():
    def library_recursion(R_q, R_qd, R_qdd, R_b, G_q, G_qd, G_qdd, h, beta, gamma):
        partials = ResidualPartials(R_q, R_qd, R_qdd, R_b)
        return adjoint_gradients(partials, G_q, G_qd, G_qdd, h, beta, gamma)

    return library_recursion


EXERCISES = (
    _ex_02_1,
    _ex_02_2,
    _ex_02_3,
    _ex_02_4,
)
