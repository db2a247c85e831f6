"""Design sensitivity analysis of the discrete Newmark recursion: the gradients of the conventional
formulation (Wang & Arora, Section 4.2), and the lessons' helpers.

The recursion (N1)-(N3), its predictors (q^p, qd^p) and its step matrices S_k (N4) are those of
:mod:`~dynopt_lite.formulations.time_stepping` (Newmark time stepping, Section 4.1), whose names
(:func:`~dynopt_lite.formulations.time_stepping.integrate_newmark`, ``NewmarkResponse``,
``NewmarkConvergenceError``, ``newmark_update``, ``newmark_coefficients``, ``step_coefficients``,
``COMPLEX_STEP``) are importable from here too.

For functions psi(b) = G(y_0..y_N, b) of the nodal response (the cost and every constraint of the
formulation):

* direct differentiation: differentiate (N1)-(N3) with respect to b,

      S_0 dqdd_0 = -R_b,0 ;   S_{k+1} dqdd_{k+1} = -(R_b + R_q dq^p_{k+1} + R_qd dqd^p_{k+1})    (D1)
      (dq^p, dqd^p)_{k+1} = (N1)-(N2) applied to (dq_k, dqd_k, dqdd_k, 0)                      (D2)

  then dpsi/db = G_b + sum_k (G_q dq_k + G_qd dqd_k + G_qdd dqdd_k): one recursion with nb columns.
* adjoint method: the same linear recursion run backwards (its transpose). With adjoint loads
  (qbar_k, qdbar_k, qddbar_k) initialised to (G_q, G_qd, G_qdd)^T at node k, for k = N..1:

      S_k^T lambda_k = qddbar_k + beta h^2 qbar_k + gamma h qdbar_k                           (A1)
      (qbar, qdbar, qddbar)_{k-1} += P^T (qbar_k - R_q^T lambda_k, qdbar_k - R_qd^T lambda_k)   (A2)

  with P the predictor map of (D2), and at k = 0: S_0 = R_qdd,0. Then
  dpsi/db = G_b - sum_k R_b,k^T lambda_k: one recursion with one column per function.

Forces as design variables (the conventional formulation's control values c, forces u_k = sum_j W_kj c_j
at the nodes) enter (D1) and (A1)-(A2) through R_c = R_u W (:func:`control_partials`) in place of R_b; a
free initial state enters through the start of the recursion: (dq_0, dqd_0) the identity columns in
(D1), and its adjoint the loads (A2) passes back to node 0 (:func:`adjoint_variables`).

The direct method costs a recursion per design variable, the adjoint method one per function; both
reuse the same factorizable matrices S_k. The lessons' helpers :func:`newmark_response` (the response
of a design) and :func:`design_gradients` (the conventional formulation's gradients by either method
or central differences) close the module. Array shapes: K = N + 1 nodes, n coordinates, nb design
variables, m functions; per-node partials are stacked as (K, n, n), (K, n, nb), (K, n, m).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..problem import Problem, Response
from ..validation import check_choice, check_finite_scalar, check_nodes
from .time_stepping import (
    COMPLEX_STEP,
    NewmarkConvergenceError,
    NewmarkResponse,
    integrate_newmark,
    newmark_coefficients,
    newmark_update,
    step_coefficients,
)

__all__ = [
    "COMPLEX_STEP",
    "FD_STEP",
    "GRADIENT_METHODS",
    "DesignGradients",
    "NewmarkConvergenceError",
    "NewmarkResponse",
    "ResidualPartials",
    "adjoint_gradients",
    "adjoint_variables",
    "control_partials",
    "design_gradients",
    "direct_sensitivities",
    "finite_differences",
    "integrate_newmark",
    "newmark_coefficients",
    "newmark_response",
    "newmark_update",
    "residual_partials",
    "step_coefficients",
]

#: the design sensitivity analyses ("auto": the one with fewer recursions)
GRADIENT_METHODS = ("auto", "direct", "adjoint")
#: relative step of the central differences that check them
FD_STEP = 1e-6


# -- partial derivatives of the residual at every node (vectorized complex steps) ----------------------
@dataclass
class ResidualPartials:
    """R_q, R_qd, R_qdd (K, n, n), R_b (K, n, nb) and R_u (K, n, nu; None without forces) at the
    nodes of a response."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    b: np.ndarray
    u: np.ndarray | None = None

    def with_parameters(self, R_theta: np.ndarray) -> ResidualPartials:
        """The same state partials with the parameter partials R_theta (K, n, n_theta) as R_b: the
        recursions below then differentiate with respect to theta (design, control values, ...)."""
        return ResidualPartials(self.q, self.qd, self.qdd, R_theta, self.u)

    def step_matrices(self, h, beta: float, gamma: float) -> np.ndarray:
        """S_k of (N4) for k >= 1 (with the step h_{k-1} that reaches node k; ``h`` the steps (K-1,)
        or one step for all), and S_0 = R_qdd at the initial node (q_0, qd_0 fixed)."""
        c_q, c_qd, _ = step_coefficients(h, self.q.shape[0] - 1, beta, gamma)
        S = self.qdd.copy()
        S[1:] += c_qd[:, None, None] * self.qd[1:] + c_q[:, None, None] * self.q[1:]
        return S


def residual_partials(model, response: Response, design_names) -> ResidualPartials:
    """Partials of R at every node by complex steps: 3 n + nb (+ nu with forces) residual
    evaluations on all nodes."""
    t, q, qd, qdd, u, p = response.t, response.q, response.qd, response.qdd, response.u, response.p
    n, K = q.shape

    def derivative(dq=0.0, dqd=0.0, dqdd=0.0, params=p, du=0.0):
        r = model.residual(t, q + dq, qd + dqd, qdd + dqdd, u + du if u is not None else None, params)
        return (np.imag(r) / COMPLEX_STEP).T  # (K, n)

    blocks = {}
    for kind in ("q", "qd", "qdd"):
        out = np.empty((K, n, n))
        for i in range(n):
            step = np.zeros((n, K), dtype=complex)
            step[i, :] = 1j * COMPLEX_STEP
            out[:, :, i] = derivative(**{f"d{kind}": step})
        blocks[kind] = out
    Rb = np.empty((K, n, len(design_names)))
    for j, name in enumerate(design_names):
        params = dict(p)
        params[name] = p[name] + 1j * COMPLEX_STEP
        Rb[:, :, j] = derivative(params=params)
    Ru = None
    if u is not None:
        Ru = np.empty((K, n, u.shape[0]))
        for i in range(u.shape[0]):
            step = np.zeros(u.shape, dtype=complex)
            step[i, :] = 1j * COMPLEX_STEP
            Ru[:, :, i] = derivative(du=step)
    return ResidualPartials(blocks["q"], blocks["qd"], blocks["qdd"], Rb, Ru)


def control_partials(partials: ResidualPartials, W: np.ndarray) -> np.ndarray:
    """R_c (K, n, nu M): the partials of R at every node in the control values c (nu, M, flattened
    column by column, entry i + nu j) of forces u_k = sum_j W_kj c_j (W (K, M), see
    :mod:`~dynopt_lite.formulations.control_grid`): R_u,k[:, i] W_kj."""
    K, n, nu = partials.u.shape
    return np.einsum("kni,kj->knji", partials.u, W).reshape(K, n, W.shape[1] * nu)


# -- design sensitivity analysis (Section 4.2) -----------------------------------------------------
def direct_sensitivities(
    partials: ResidualPartials, h: float, beta: float = 0.25, gamma: float = 0.5, dq0=None, dqd0=None
):
    """Direct differentiation (D1)-(D2): dq/db, dqd/db, dqdd/db at the nodes, each (K, n, nb).

    ``dq0``, ``dqd0`` (n, nb): the sensitivities of the initial state (default zero: a given
    initial state; the identity columns of an initial state that is itself a variable). At node 0,
    S_0 dqdd_0 = -(R_b,0 + R_q,0 dq_0 + R_qd,0 dqd_0)."""
    K, n, nb = partials.b.shape
    S = partials.step_matrices(h, beta, gamma)
    c_q, c_qd, P = step_coefficients(h, K - 1, beta, gamma)
    dq, dqd, dqdd = (np.zeros((K, n, nb)) for _ in range(3))
    load0 = partials.b[0]
    if dq0 is not None:
        dq[0], dqd[0] = dq0, dqd0
        load0 = load0 + partials.q[0] @ dq0 + partials.qd[0] @ dqd0
    dqdd[0] = -np.linalg.solve(S[0], load0)
    for k in range(K - 1):
        dq_pred, dqd_pred = np.tensordot(P[k], np.array([dq[k], dqd[k], dqdd[k]]), axes=1)  # (D2)
        load = partials.b[k + 1] + partials.q[k + 1] @ dq_pred + partials.qd[k + 1] @ dqd_pred
        dqdd[k + 1] = -np.linalg.solve(S[k + 1], load)  # (D1)
        dq[k + 1], dqd[k + 1] = dq_pred + c_q[k] * dqdd[k + 1], dqd_pred + c_qd[k] * dqdd[k + 1]
    return dq, dqd, dqdd


def adjoint_gradients(
    partials: ResidualPartials, G_q, G_qd, G_qdd, h: float, beta: float = 0.25, gamma: float = 0.5
) -> np.ndarray:
    """Adjoint method (A1)-(A2): the implicit part sum_k (dpsi/dy_k)(dy_k/db) of m functions, (m, nb).

    Parameters
    ----------
    partials : ResidualPartials
    G_q, G_qd, G_qdd : ndarray (K, n, m)
        Partials of the m functions with respect to the nodal values (transposed per node).
    """
    lam, _, _ = adjoint_variables(partials, G_q, G_qd, G_qdd, h, beta, gamma)
    return -np.einsum("knb,knm->mb", partials.b, lam)


def adjoint_variables(partials: ResidualPartials, G_q, G_qd, G_qdd, h: float, beta: float = 0.25, gamma: float = 0.5):
    """The adjoint variables of the recursion (A1)-(A2), each (K, n, m) for m functions.

    Returns
    -------
    lam : ndarray (K, n, m)
        lambda_k of (A1), the adjoint of the step equation (N3) at node k.
    q_pred_bar, qd_pred_bar : ndarray (K, n, m)
        The adjoints of the predictors (q^p_k, qd^p_k) of (A2), q_bar_k - R_q,k^T lambda_k and
        qd_bar_k - R_qd,k^T lambda_k: at k >= 1 the loads node k passes back through the Newmark
        relations (N1)-(N2) of interval k-1, at k = 0 dpsi/dq_0 and dpsi/dqd_0 (the initial state).
    """
    c_q, c_qd, P = step_coefficients(h, partials.q.shape[0] - 1, beta, gamma)
    S = partials.step_matrices(h, beta, gamma)
    q_bar, qd_bar, qdd_bar = (np.array(G, dtype=float, copy=True) for G in (G_q, G_qd, G_qdd))
    lam, q_pred_bar, qd_pred_bar = (np.zeros_like(q_bar) for _ in range(3))
    for k in range(q_bar.shape[0] - 1, -1, -1):
        load = qdd_bar[k] + (c_q[k - 1] * q_bar[k] + c_qd[k - 1] * qd_bar[k] if k else 0.0)  # S_0 = R_qdd,0
        lam[k] = np.linalg.solve(S[k].T, load)  # (A1)
        q_pred_bar[k] = q_bar[k] - partials.q[k].T @ lam[k]
        qd_pred_bar[k] = qd_bar[k] - partials.qd[k].T @ lam[k]
        if k:
            for j, target in enumerate((q_bar, qd_bar, qdd_bar)):  # (A2)
                target[k - 1] += P[k - 1, 0, j] * q_pred_bar[k] + P[k - 1, 1, j] * qd_pred_bar[k]
    return lam, q_pred_bar, qd_pred_bar


# -- the lessons' helpers: the response and the gradients of the conventional formulation ----------------
def newmark_response(
    problem: Problem, design=None, nodes: int = 101, beta: float = 0.25, gamma: float = 0.5
) -> NewmarkResponse:
    """Nodal response of Newmark's method (N1)-(N3) for a design (default: the problem's start).

    Returns a :class:`~dynopt_lite.formulations.time_stepping.NewmarkResponse` (t, q, qd, qdd, u, p,
    newton_iterations) on the uniform grid of ``nodes`` points; forces fixed at ``force_start``.
    """
    if problem.initial_state is None:
        raise ValueError(f"newmark_response: problem {problem.name!r} has no initial_state")
    nodes = check_nodes(nodes)
    t = np.linspace(0.0, problem.horizon, nodes)
    design = problem.design_start() if design is None else np.asarray(design, dtype=float)
    if design.shape != (len(problem.design),):
        raise ValueError(
            f"design must have {len(problem.design)} entries "
            f"({', '.join(problem.design_names)}); got shape {design.shape}"
        )
    u = np.tile(problem.force_start[:, None], (1, nodes)) if problem.model.nu else None
    q0, qd0 = problem.initial_state
    return integrate_newmark(problem.model, t, q0, qd0, u, problem.parameters(design), beta, gamma)


@dataclass
class DesignGradients:
    """Values and dense gradients of the conventional formulation's functions at z = (b, beta).

    Attributes
    ----------
    z : ndarray (nz,)
    cost : float
    constraints : ndarray (n_g,)
    cost_gradient : ndarray (nz,)
    constraint_jacobian : ndarray (n_g, nz)
    method : str
        "fd", "direct" or "adjoint".
    time_s : float
        Wall time of the evaluation (values and gradients), s.
    simulations : int
        Newmark integrations it took (1 for direct and adjoint, 1 + 2 nz for central differences).
    groups : list of (name, slice)
        Constraint group rows.
    """

    z: np.ndarray
    cost: float
    constraints: np.ndarray
    cost_gradient: np.ndarray
    constraint_jacobian: np.ndarray
    method: str
    time_s: float
    simulations: int
    groups: list


def design_gradients(
    problem: Problem,
    design=None,
    nodes: int = 101,
    method: str = "direct",
    peak_bound: float | None = None,
    beta: float = 0.25,
    gamma: float = 0.5,
    fd_step: float = FD_STEP,
) -> DesignGradients:
    """Cost, constraints and their gradients with respect to z = (b, beta) by ``method``.

    Parameters
    ----------
    problem : Problem
    design : array (nb,), optional
        Default: the problem's starting design.
    nodes : int
    method : {"direct", "adjoint", "fd", "auto"}
        Direct differentiation or adjoint method of the Newmark recursion, or central differences
        (relative step ``fd_step``).
    peak_bound : float, optional
        The artificial variable beta of a peak cost (default: max_j |r(t_j)| at the design).
    """
    from .conventional import Conventional  # the formulation imports this module's recursion

    check_choice("method", method, ("fd",) + GRADIENT_METHODS)
    conv = Conventional(problem, nodes, beta=beta, gamma=gamma)
    z = conv.start(design)
    if peak_bound is not None and conv.has_peak:
        z[conv.nb] = check_finite_scalar("peak_bound", peak_bound)
    conv.trace_functions()  # one-off set-up, left out of the timing
    conv.clear_cache()
    conv.counts["simulations"] = 0
    start = time.perf_counter()
    if method == "fd":
        cost, g, df, dg = finite_differences(conv, z, fd_step)
    else:
        method = conv.choose_method(method)
        cost, g, df, dg = conv.gradients(z, method)
    elapsed = time.perf_counter() - start
    groups = [(group.name, group.slice) for group in conv.functions.groups]
    return DesignGradients(z, cost, g, df, dg, method, elapsed, conv.counts["simulations"], groups)


def finite_differences(conv, z, step: float = FD_STEP):
    """(cost, g, dcost/dz, dg/dz) of the conventional formulation ``conv`` by central differences,
    step ``step * max(1, |z_i|)``.

    Only the entries theta before beta (control values, free initial state, design) need new
    simulations (1 + 2 n_theta in all): beta does not enter the response, so its differences
    re-evaluate the functions on the response at z.
    """
    z = np.asarray(z, dtype=float)
    cost, g = conv.values(z)
    response = conv.evaluated(z)["response"]
    dz = np.zeros((1 + conv.n_g, conv.nz))
    for i in range(conv.nz):
        delta = step * max(1.0, abs(z[i]))
        plus, minus = z.copy(), z.copy()
        plus[i] += delta
        minus[i] -= delta
        if i < conv.n_theta:
            (fp, gp), (fm, gm) = conv.values(plus), conv.values(minus)
        else:
            (fp, gp), (fm, gm) = conv.functions_on(response, plus), conv.functions_on(response, minus)
        dz[:, i] = (np.concatenate([[fp], gp]) - np.concatenate([[fm], gm])) / (2 * delta)
    return cost, g, dz[0], dz[1:]
