"""Step 4 of the SQP (stated in full in the package docstring): the line search on the l1 merit function

    phi(y) = f(y) + sum_i nu_i v_i(y),   v_i(y) = max(lbg_i - g_i(y), g_i(y) - ubg_i, 0),

with one penalty per row (Powell's, :func:`penalties`), Armijo's backtracking along the step
(:func:`armijo_search`) and one second-order correction after a failed full step
(:func:`second_order_correction`, the remedy for the Maratos effect of curved constraints).
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

from .qp import sides

ARMIJO = 1e-4
MIN_STEP = 1e-10
#: fraction rho of the violation's decrease that the QP model of phi must reach (eq. 18.36: 1 - rho)
MODEL_DECREASE = 0.9


def curvature(H, d) -> float:
    """d' H d for a CasADi matrix H."""
    return float(d @ np.ravel(np.array(ca.mtimes(H, ca.DM(d)))))


def merit(problem, y, nu):
    """phi(y) = f(y) + sum_i nu_i v_i(y) and the values f, g."""
    f, g = problem.values(y, problem.params)
    f, g = float(f), np.ravel(np.array(g))
    return f + float(nu @ problem.violation(g)), f, g


def penalties(nu, mu_g, elastic, c, d, H, decrease):
    """Powell's penalties for the step d with row multipliers mu_g: at least 1.1 |mu_i|, else halfway
    down to it (never lowered after an elastic QP, whose penalties were raised to make it decrease v);
    and, if d is no descent direction of the merit function with these penalties, raised until the QP
    model of the merit function decreases (Nocedal and Wright, eq. 18.36):
    c' d + max(d' H d, 0) / 2 <= (1 - rho) sum_i nu_i (v_i - v_lin_i), rho = 0.1.
    ``decrease`` is v - v_lin, the decrease of every row's violation that the QP predicts."""
    nu = np.maximum(1.1 * np.abs(mu_g), nu if elastic else (nu + 1.1 * np.abs(mu_g)) / 2)
    if float(c @ d) - float(nu @ decrease) >= 0 and float(nu @ decrease) > 0:
        model = float(c @ d) + max(curvature(H, d), 0.0) / 2
        nu = nu * max(1.0, model / (MODEL_DECREASE * float(nu @ decrease)))
    return nu


class Correction(NamedTuple):
    """An accepted second-order correction: the corrected point, its QP's multipliers and working set."""

    y: np.ndarray
    mu_y: np.ndarray
    mu_g: np.ndarray
    sides: tuple


class SearchResult(NamedTuple):
    """The line search's answer: the last step length tried, the accepted point (None if none) and the
    second-order correction that gave it (None for a point on the step)."""

    alpha: float
    y: np.ndarray | None
    correction: Correction | None


def armijo_search(problem, y, d, nu, phi, slope, correct=None) -> SearchResult:
    """Backtracking alpha = 1, 1/2, ... down to MIN_STEP from y along d until Armijo's condition holds
    for the merit function with penalties nu (phi: its value at y, slope: D). ``correct(g_full)``, if
    given, is the second-order correction after a failed full step (g_full: g(y + d)); it returns
    (d_soc, mu_y, mu_g, sides) or None."""
    lby, uby = problem.bounds[:2]
    alpha = 1.0
    while alpha >= MIN_STEP:
        y_try = np.clip(y + alpha * d, lby, uby)
        phi_try, _, g_try = merit(problem, y_try, nu)
        if phi_try <= phi + ARMIJO * alpha * slope:
            return SearchResult(alpha, y_try, None)
        if alpha == 1.0 and correct is not None:
            corrected = correct(g_try)
            if corrected is not None:
                d_soc, mu_y, mu_g, working_set = corrected
                y_soc = np.clip(y + d_soc, lby, uby)
                if merit(problem, y_soc, nu)[0] <= phi + ARMIJO * slope:
                    return SearchResult(alpha, y_soc, Correction(y_soc, mu_y, mu_g, working_set))
        alpha /= 2
    return SearchResult(alpha, None, None)


def second_order_correction(qp, working_set_step, H, c, A, d, g_full, y, step, nu, lam_size):
    """The QP at y again with the constraint values g(y + d) - A d (``g_full``: g(y + d)), by the
    working-set step on the step's working set (not after an elastic QP) or else by the QP solver
    (elastic with penalties nu after an elastic QP), warm-started from the step's multipliers;
    (d_soc, mu_y, mu_g, sides) or None if the QP solver fails.

    ``qp`` is a :class:`dynopt_lite.solvers.sqp.qp.ConicQP`, ``working_set_step`` a
    :class:`dynopt_lite.solvers.sqp.qp.WorkingSetStep` or None (the option is off), ``step`` the
    step's record (:class:`dynopt_lite.solvers.sqp.loop.Step`)."""
    g_shift = g_full - np.ravel(np.array(ca.mtimes(A, ca.DM(d))))
    solution = None
    if working_set_step is not None and not step.elastic:
        solution = working_set_step(H, c, A, g_shift, y, step.sides, lam_size)
    if solution is not None:
        return solution
    qp_solution = qp(H, c, A, g_shift, y, (step.mu_y, step.mu_g), nu if step.elastic else None)
    if not qp_solution.ok:
        return None
    mu_y, mu_g = qp_solution.mu_y, qp_solution.mu_g
    return qp_solution.d, mu_y, mu_g, sides(qp.p, mu_y, mu_g, lam_size)
