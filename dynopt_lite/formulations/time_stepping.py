"""Newmark time stepping: the simulation inside the conventional formulation (Wang & Arora,
Section 4.1) and the step relations its design sensitivity analysis
(:mod:`~dynopt_lite.formulations.sensitivity`) differentiates.

On the grid t_0 < ... < t_N, with the step h = h_k = t_{k+1} - t_k of each interval (uniform or not;
one-step, so second order in max h_k for average acceleration), Newmark's method (Bathe 1982)
advances the nodal values y_k = (q_k, qd_k, qdd_k) by the relations of Section 6.2, written once in
:func:`dynopt_lite.formulations.newmark.newmark_relations`:

    q_{k+1}  = q_k + h qd_k + h^2 (1/2 - beta) qdd_k + h^2 beta qdd_{k+1}         (N1)
    qd_{k+1} = qd_k + h (1 - gamma) qdd_k + h gamma qdd_{k+1}                    (N2)
    R(t_{k+1}, q_{k+1}, qd_{k+1}, qdd_{k+1}, u, b) = 0                          (N3)

with (q_0, qd_0) given and qdd_0 from R(t_0, q_0, qd_0, qdd_0, u, b) = 0 (forward dynamics). By
(N1)-(N2), q_{k+1} = q^p_{k+1} + beta h^2 qdd_{k+1} and qd_{k+1} = qd^p_{k+1} + gamma h qdd_{k+1},
where the predictors (q^p, qd^p) are (N1)-(N2) with qdd_{k+1} = 0; (N3) is then an equation in
qdd_{k+1} alone, solved by Newton's method with the step matrix

    S_{k+1} = R_qdd + gamma h R_qd + beta h^2 R_q        (partials of R at node k+1)    (N4)

obtained by the complex step on the residual (exact to round-off; the residual is complex-safe).
Array shapes: K = N + 1 nodes, n coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import xp
from ..problem import Response
from ..solvers.base import EvaluationError
from .newmark import newmark_relations

COMPLEX_STEP = 1e-30


class NewmarkConvergenceError(EvaluationError):
    """Newton's method on the Newmark step equation (N3) did not converge."""

    status = "newmark_failed"


# -- the Newmark relations (N1)-(N2), from the one source shared with the Newmark formulation --------
def newmark_update(q, qd, qdd, qdd_next, h: float, beta: float, gamma: float):
    """(q_{k+1}, qd_{k+1}) by (N1)-(N2) for column blocks (rows, 1) (NumPy or CasADi).

    The relations of :func:`~dynopt_lite.formulations.newmark.newmark_relations` have unit coefficient
    on q_{k+1} and qd_{k+1}, so q_{k+1} = -r_q evaluated with q_{k+1} = 0 (likewise qd_{k+1}).
    """
    zero = 0 * q
    r_q, r_qd = newmark_relations(
        xp.hstack([q, zero]), xp.hstack([qd, zero]), xp.hstack([qdd, qdd_next]), h, beta, gamma
    )
    return -r_q, -r_qd


def _advance(q, qd, qdd, qdd_next, h, beta, gamma):
    """:func:`newmark_update` for NumPy arrays of any (equal) shape, entry by entry."""
    shape = np.shape(q)
    column = lambda x: np.reshape(np.broadcast_to(x, shape), (-1, 1))  # noqa: E731
    q1, qd1 = newmark_update(column(q), column(qd), column(qdd), column(qdd_next), h, beta, gamma)
    return np.reshape(q1, shape), np.reshape(qd1, shape)


def newmark_coefficients(h: float, beta: float, gamma: float):
    """Coefficients of the linear relations (N1)-(N2), read off :func:`newmark_update`.

    Returns
    -------
    corrector : (float, float)
        d q_{k+1} / d qdd_{k+1} = beta h^2 and d qd_{k+1} / d qdd_{k+1} = gamma h.
    predictor : ndarray (2, 3)
        The predictor map P: (q^p, qd^p)_{k+1} = P (q_k, qd_k, qdd_k) entry by entry.
    """
    corrector = tuple(float(c) for c in _advance(0.0, 0.0, 0.0, 1.0, h, beta, gamma))
    units = np.eye(3)
    predictor = np.array([_advance(*units[j], 0.0, h, beta, gamma) for j in range(3)]).T
    return corrector, predictor


def step_coefficients(h, steps: int, beta: float, gamma: float):
    """:func:`newmark_coefficients` of every step of a grid: ``h`` the steps (steps,) or one step for
    all, s. Returns c_q, c_qd (steps,) and P (steps, 2, 3), each distinct step computed once."""
    widths = np.broadcast_to(np.asarray(h, dtype=float), (steps,))
    distinct, which = np.unique(widths, return_inverse=True)
    coefficients = [newmark_coefficients(float(w), beta, gamma) for w in distinct]
    c_q = np.array([c[0][0] for c in coefficients])[which]
    c_qd = np.array([c[0][1] for c in coefficients])[which]
    P = np.array([c[1] for c in coefficients]).reshape(-1, 2, 3)[which]
    return c_q, c_qd, P


# -- the simulation -------------------------------------------------------------------------------
@dataclass
class NewmarkResponse(Response):
    """Nodal response of Newmark's method (a :class:`~dynopt_lite.problem.Response`, so the problem's
    functions accept it), with the Newton iterations of every step (entry 0: forward dynamics)."""

    newton_iterations: np.ndarray = None


def integrate_newmark(
    model, t, q0, qd0, u, p, beta: float = 0.25, gamma: float = 0.5, tol: float = 1e-12, max_iter: int = 25
) -> NewmarkResponse:
    """Integrate the model's equations of motion by Newmark's method (N1)-(N3) on the grid ``t``.

    Parameters
    ----------
    model : Model
    t : ndarray (K,)
        Grid, s (uniform or not: step k is t_{k+1} - t_k).
    q0, qd0 : array (n,)
        Initial state (SI).
    u : ndarray (nu, K) or None
        Forces at the nodes (held as given).
    p : mapping
        Parameter values (real numbers).
    beta, gamma : float
        Newmark parameters (1/4, 1/2: average acceleration, unconditionally stable, second order).
    tol : float
        Newton stops when its correction is below ``tol * (1 + |qdd_{k+1}|)`` (so a model linear in
        the state takes 2 iterations per step: the second confirms the first).
    max_iter : int

    Raises
    ------
    NewmarkConvergenceError
        When a step's Newton iteration does not converge (the time and residual are named).
    """
    n, K = model.n, t.size
    steps_q, steps_qd, steps_P = step_coefficients(np.diff(t), K - 1, beta, gamma)
    q, qd, qdd = np.zeros((n, K)), np.zeros((n, K)), np.zeros((n, K))
    q[:, 0], qd[:, 0] = q0, qd0
    u0 = u[:, :1] if u is not None else None
    qdd[:, 0] = np.real(model.forward_dynamics(t[:1], q[:, :1], qd[:, :1], u0, p))[:, 0]
    iterations = np.zeros(K, dtype=int)
    for k in range(K - 1):
        c_q, c_qd = steps_q[k], steps_qd[k]
        q_pred, qd_pred = steps_P[k] @ np.array([q[:, k], qd[:, k], qdd[:, k]])  # predictors of (N1)-(N2)

        def residual(a, k=k, q_pred=q_pred, qd_pred=qd_pred, c_q=c_q, c_qd=c_qd):
            """R of (N3) at trial accelerations a, block (n, J): one trial per column."""
            J = a.shape[1]
            uk = np.repeat(u[:, k + 1 : k + 2], J, axis=1) if u is not None else None
            return model.residual(
                np.full(J, t[k + 1]), q_pred[:, None] + c_q * a, qd_pred[:, None] + c_qd * a, a, uk, p
            )

        # Newton from the previous acceleration; one block of n + 1 trial columns gives R (column 0)
        # and S_{k+1} of (N4) (complex steps along e_1..e_n in the other columns)
        a = qdd[:, k].copy()
        directions = np.hstack([np.zeros((n, 1)), 1j * COMPLEX_STEP * np.eye(n)])
        for iteration in range(1, max_iter + 1):  # noqa: B007 (the count is read after the loop)
            block = residual(a[:, None] + directions)
            r, S = np.real(block[:, 0]), np.imag(block[:, 1:]) / COMPLEX_STEP
            correction = np.linalg.solve(S, r)
            a = a - correction
            if np.linalg.norm(correction) <= tol * (1.0 + np.linalg.norm(a)):
                break
        else:
            raise NewmarkConvergenceError(
                f"Newmark: Newton did not converge at t = {t[k + 1]:.6g} s after {max_iter} iterations "
                f"(last correction {np.linalg.norm(correction):.3g}); reduce the time step or raise "
                f"newton_max_iter"
            )
        qdd[:, k + 1] = np.real(a)
        q[:, k + 1], qd[:, k + 1] = q_pred + c_q * qdd[:, k + 1], qd_pred + c_qd * qdd[:, k + 1]
        iterations[k + 1] = iteration
    return NewmarkResponse(t, q, qd, qdd, u, p, newton_iterations=iterations)
