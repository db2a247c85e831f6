"""The Newmark recursion (N1)-(N3) as CasADi expressions of the design: the conventional
formulation's node values on the CasADi path (:mod:`dynopt_lite.formulations.conventional`).

Each step's equation (N3) is solved by a fixed number of Newton steps from qdd_k: for models whose
residual R is affine in (q, qd, qdd) one step is exact (:func:`newton_steps_needed` gives 1),
otherwise 4, and algorithmic differentiation differentiates the truncated iteration. Each step is a
CasADi Function of local symbols, inlined on the history, so the expression graph grows by one
step's operations per grid point.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import xp
from .time_stepping import newmark_update


def newton_steps_needed(problem, t, forces) -> int:
    """1 when the model's residual is affine in (q, qd, qdd) (one Newton step is exact), else 4.

    ``forces``: (nu, K) at the nodes or None."""
    n, model, nb = problem.model.n, problem.model, len(problem.design)
    q, qd, qdd = (ca.SX.sym(s, n, 1) for s in ("q", "qd", "qdd"))
    b = ca.SX.sym("b", nb)
    p = problem.parameters([b[i] for i in range(nb)])
    u = forces
    r = model.residual(t[:1], q, qd, qdd, xp.constant(u[:, :1], q) if u is not None else None, p)
    states = ca.vertcat(q, qd, qdd)
    affine = not ca.depends_on(ca.jacobian(r, states), states)
    return 1 if affine else 4


def symbolic_recursion(
    problem,
    t,
    h,
    forces,
    nz: int,
    z,
    newton_steps: int,
    beta: float,
    gamma: float,
    design_start: int = 0,
    initial_state=None,
):
    """(q, qd, qdd, u) blocks (n, K) of the recursion on the grid ``t`` at the decision
    vector ``z`` (SX, or MX: then the steps are calls of SX Functions, not inlined), the design its
    entries from ``design_start``, from ``initial_state`` (a pair of (n, 1) expressions of z;
    default the problem's given one); ``h`` the steps (K-1,) or one step for all, s. ``forces``:
    (nu, K) numbers or an expression of z (the control values), or None."""
    model, n, nb = problem.model, problem.model.n, len(problem.design)
    u = forces
    z_local = ca.SX.sym("z", nz)
    p = problem.parameters([z_local[design_start + i] for i in range(nb)])
    if initial_state is None:
        initial_state = (ca.DM(np.asarray(v, dtype=float)) for v in problem.initial_state)
    q0, qd0 = initial_state
    u_local = ca.SX.sym("u", u.shape[0]) if u is not None else None
    u_in = [u_local] if u is not None else []
    if u is not None and not xp.is_symbolic(u):
        u = ca.DM(np.asarray(u, dtype=float))
    u_at = (lambda k: [u[:, k]]) if u is not None else (lambda k: [])  # noqa: E731
    steps = np.broadcast_to(np.asarray(h, dtype=float), (t.size - 1,))
    q_k, qd_k, qdd_k, a = (ca.SX.sym(s, n) for s in ("q_k", "qd_k", "qdd_k", "a"))
    a0 = ca.Function("qdd0", [q_k, qd_k, z_local, *u_in], [model.forward_dynamics(t[:1], q_k, qd_k, u_local, p)])
    qs, qds, qdds = [q0], [qd0], [a0(q0, qd0, z, *u_at(0))]
    for k in range(t.size - 1):
        h = float(steps[k])
        # one step of (N3) in local symbols, wrapped as a Function and inlined on the history
        q1, qd1 = newmark_update(q_k, qd_k, qdd_k, a, h, beta, gamma)
        r = model.residual(t[k + 1 : k + 2], q1, qd1, a, u_local, p)
        newton = ca.Function("newton", [a, q_k, qd_k, qdd_k, z_local, *u_in], [r, ca.jacobian(r, a)])
        guess = qdd_k
        for _ in range(newton_steps):
            r_value, S_value = newton(guess, q_k, qd_k, qdd_k, z_local, *u_in)
            guess = guess - ca.solve(S_value, r_value)
        q_next, qd_next = newmark_update(q_k, qd_k, qdd_k, guess, h, beta, gamma)
        step = ca.Function("step", [q_k, qd_k, qdd_k, z_local, *u_in], [q_next, qd_next, guess])
        q_new, qd_new, a_new = step(qs[-1], qds[-1], qdds[-1], z, *u_at(k + 1))
        qs.append(q_new)
        qds.append(qd_new)
        qdds.append(a_new)
    return ca.horzcat(*qs), ca.horzcat(*qds), ca.horzcat(*qdds), u
