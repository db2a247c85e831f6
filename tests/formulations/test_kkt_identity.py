r"""The two halves of the report are one KKT system: the multipliers of the simultaneous Newmark
formulation's state equations are the adjoint variables of the conventional formulation's Newmark
recursion, for the Lagrangian, at the same optimum, grid, beta and gamma.

Derivation (n DOF, K = N + 1 nodes, y_k = (q_k, qd_k, qdd_k)). The Newmark formulation's rows are
R_k = R(t_k, y_k, b) (group ``eom``, k = 0..N), r^q_k = q_{k+1} - q^p_{k+1} - beta h^2 qdd_{k+1} and
r^qd_k = qd_{k+1} - qd^p_{k+1} - gamma h qdd_{k+1} (``newmark_q``, ``newmark_qd``, k = 0..N-1, with the
predictors (q^p, qd^p)_{k+1} = P y_k), the initial state q_0 - q0, qd_0 - qd0 (``initial_state``) and
the functions P_i(y, b, beta) of the problem (``displacement``, ``peak_force``). With the Solution's
convention its Lagrangian is

    L = f + sum_i mu_i P_i + sum_k (lambda_k . R_k + xi_{k+1} . r^q_k + eta_{k+1} . r^qd_k)
          + xi_0 . (q_0 - q0) + eta_0 . (qd_0 - qd0) + nu . z,

and stationarity in q_k, qd_k, qdd_k reads (G = d psi / d y for psi = f + mu . P, P_ij the predictor
map's entries; the terms with xi_{K}, eta_{K} are absent)

    G_q,k   + R_q,k^T lambda_k   + xi_k  - xi_{k+1}                        = 0
    G_qd,k  + R_qd,k^T lambda_k  + eta_k - h xi_{k+1} - eta_{k+1}          = 0
    G_qdd,k + R_qdd,k^T lambda_k - beta h^2 xi_k - gamma h eta_k
            - P_02 xi_{k+1} - P_12 eta_{k+1}                               = 0   (no xi_0, eta_0 term at k = 0)

The conventional formulation's adjoint recursion (A1)-(A2) of :mod:`dynopt_lite.formulations.sensitivity`, run for
the one function psi with loads G, accumulates q_bar_k = G_q,k + P_00 pbar^q_{k+1} + P_10 pbar^qd_{k+1}
(likewise qd_bar, qdd_bar), solves S_k^T lambda^A_k = qdd_bar_k + beta h^2 q_bar_k + gamma h qd_bar_k
with S_k = R_qdd + gamma h R_qd + beta h^2 R_q (S_0 = R_qdd,0, load qdd_bar_0), and forms the predictor
adjoints pbar^q_k = q_bar_k - R_q,k^T lambda^A_k, pbar^qd_k = qd_bar_k - R_qd,k^T lambda^A_k. Substituting

    lambda_k = -lambda^A_k,    xi_k = -pbar^q_k,    eta_k = -pbar^qd_k        (k = 0..N)

turns the first two stationarity rows into the definitions of pbar^q_k, pbar^qd_k (with the accumulation
of q_bar, qd_bar) and the third into (A1). The recursion has a unique solution, so the multipliers of
``eom``, ``newmark_q`` (row k-1 for node k), ``newmark_qd`` and ``initial_state`` (xi_0, eta_0: the
derivative of psi with respect to the initial state, with a minus sign) are the negated adjoint
variables. No scaling enters: both sides are in the problem's units (the Solution's multipliers are
unscaled, the adjoint works on the unscaled functions). The remaining stationarity in the design,
G_b + sum_k R_b,k^T lambda_k + nu_b = 0, is the conventional formulation's reduced gradient of the
Lagrangian vanishing: checked too.
"""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.formulations.conventional import Conventional
from dynopt_lite.formulations.sensitivity import adjoint_variables, residual_partials
from dynopt_lite.nlp import NLP

NODES = 101
TIGHT = {"ipopt.tol": 1e-12}


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("beta, gamma", [(0.25, 0.5), (0.3025, 0.6)])
def test_newmark_multipliers_are_the_conventional_adjoint_variables(beta, gamma):
    problem = isolator_problem()
    solution = dl.solve(
        problem, "newmark", NODES, "casadi", formulation_options={"beta": beta, "gamma": gamma}, **TIGHT
    )
    assert solution.success, solution.message
    mu = solution.multipliers
    K, n = NODES, problem.model.n

    # psi = f + mu . P on the conventional formulation's functions of the nodal values
    conv = Conventional(problem, NODES, beta=beta, gamma=gamma)
    functions = conv.functions
    layout = functions.layout
    w = layout.pack(
        {
            "q": solution.q,
            "qd": solution.qd,
            "qdd": solution.qdd,
            "design": solution.design_vector,
            "peak": [solution.z[solution.stats["peak_index"]]],
        }
    )
    nlp = NLP(functions, w, scaling=False)
    jacobian = nlp.numeric().jacobian_unscaled(w).tocsr()
    weights = np.concatenate([np.ones(nlp.n_f)] + [mu[group.name] for group in functions.groups])
    gradient = np.asarray(jacobian.T @ weights).ravel()
    loads = [gradient[layout.blocks[name].slice].reshape(K, n, 1) for name in ("q", "qd", "qdd")]

    partials = residual_partials(problem.model, solution.response(), problem.design_names)
    lam, q_pred_bar, qd_pred_bar = adjoint_variables(partials, *loads, conv.h, beta, gamma)

    assert _relative(mu["eom"].reshape(K, n), -lam[:, :, 0]) < 1e-6
    assert _relative(mu["newmark_q"].reshape(K - 1, n), -q_pred_bar[1:, :, 0]) < 1e-6
    assert _relative(mu["newmark_qd"].reshape(K - 1, n), -qd_pred_bar[1:, :, 0]) < 1e-6
    assert _relative(mu["initial_state"], -np.concatenate([q_pred_bar[0, :, 0], qd_pred_bar[0, :, 0]])) < 1e-6

    # the design row of stationarity: the reduced gradient of the Lagrangian plus the bound multipliers
    design_gradient = gradient[layout.blocks["design"].slice]
    reduced = design_gradient - np.einsum("knb,kn->b", partials.b, lam[:, :, 0])
    assert np.max(np.abs(reduced + mu["bounds:design"])) < 1e-6 * np.max(np.abs(design_gradient))
