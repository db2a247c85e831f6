"""Error estimate per interval: the residual of the equations of motion along a solution's interpolant.

Every formulation returns a formulation-consistent interpolant t -> (q, qd, qdd, u) that is a
polynomial of low degree on each grid interval [t_k, t_{k+1}] (cubic q for TR, Newmark, HS, CD,
Hermite, Spline and the conventional formulation) and, for a model with first-order states x, the
interpolant ``states(t)`` of x (:func:`dynopt_lite.formulations.first_order.state_interpolant`: the
Hermite-Simpson cubic for HS and Hermite, the trapezoidal rule's quadratic for the others). Along
them the model's residual

    R(t) = M(q_I, p) qdd_I + h(t, q_I, qd_I, x_I, p) - B u_I                          (N, per equation)

(:meth:`dynopt_lite.models.base.Model.equations`, the one statement of the dynamics), the kinematic
residual qd_I - d/dt q_I (m/s) and the first-order residual d/dt x_I - g(t, q_I, qd_I, x_I, u_I)
(:meth:`~dynopt_lite.models.base.Model.state_derivative`) vanish for the exact solution and not, in
general, for the discrete one. This module measures them and turns them into errors of the whole
state y = (q, qd, x) (m = 2 n + nx rows; y = (q, qd) without first-order states).

Quadrature. On each interval the P = 7 Gauss-Legendre points s_c in (0, 1) (exact for polynomials of
degree 2P - 1 = 13, far above every method's order) carry all evaluations. Derivatives of the
interpolant and integrals from t_k are the exact ones of its degree-(P - 1) polynomial fit through the
P points (differentiation matrix D and integration matrix S on the points: exact for an interpolant
of degree below P, O(h^P) accurate otherwise), so nothing assumes a uniform grid: every interval
uses its own length h_k = t_{k+1} - t_k of the solution's node times.

Reported per interval k and equation i, in the problem's units:

* ``residual[i, k] = (1 / h_k) int_k |R_i| dt``: the mean equation residual with the interpolant's own
  qdd_I (N, or N m for a rotational coordinate), and ``relative_residual = residual / equation_scale``
  with the equation's scale

      S_i = max over the nodes of ( |M qdd|_i + |h|_i + |B u|_i ),

  the size of the terms that balance in equation i (each term from the residual itself:
  M qdd = R(qdd) - R(qdd = 0), h = R(qdd = 0, u = 0), B u = h - R(qdd = 0); with first-order states
  h = R(qdd = 0, u = 0, x = 0) and B u the part that u and x contribute, as the actuator forces x of
  :class:`~dynopt_lite.models.activation.ForceActivation`); a residual small against S_i is small
  against the equation's own forces, whatever its units. Rows (0, N) for a model without coordinates.
* ``kinematic[i, k] = (1 / h_k) int_k |qd_I - d/dt q_I| dt`` (m/s): zero where the interpolant's qd is
  the derivative of its q, non-zero where q and qd are interpolated separately (HS: two cubics from
  independent nodal and midpoint variables); where q and qd are independent variables (TR, HS,
  Newmark) it is part of the discretization error, together with the jump of the interpolant at the
  nodes (below).
* ``state_residual[i, k] = (1 / h_k) int_k |d/dt x_I - g(t, q_I, qd_I, x_I, u_I)|_i dt`` (units of x_i per
  s): the mean first-order residual of each first-order state, and ``relative_state_residual =
  state_residual / rate_scale`` with the state equation's scale

      G_i = max( max over the nodes of |g_i|, w_i / T ),

  the size of the state's rate (w_i the state's scale below, T the horizon: a state at rest still has
  the scale of its own size over the horizon). Empty rows (0, N) without first-order states.
* ``local_error[j, k]`` (state units: m for q, m/s for qd, x's own units; rows q, qd, then x): Betts'
  local error of the interval (Practical Methods for Optimal Control, ch. 4), the defect that the exact
  flow from the interpolant's state at t_k leaves at t_{k+1}. With the first-order residual
  eps = (d/dt q_I - qd_I, d/dt qd_I - f(t, q_I, qd_I, x_I, u_I), d/dt x_I - g(t, q_I, qd_I, x_I, u_I)),
  where f = forward dynamics of the model
  (so M (d/dt qd_I - f) is the residual R evaluated with the acceleration of the interpolant's
  velocity; where the interpolant's qdd_I is a separate interpolation of the nodal accelerations, as
  the linear one of CD and of the conventional formulation, the state's own derivative is the one that
  moves the state), the local error delta solves

      delta' = (qd, f, g)(t, y_I + delta, u_I) - d/dt y_I   (second-order structure: delta_q' = delta_qd - eps_q),
      delta(t_k) = 0,

  by collocation at the Gauss points, delta(s_c) = h_k sum_j S_cj F_j(delta) (the residual integrated
  from t_k by the quadrature; F the right-hand side above), solved by Newton's method with the
  Jacobian A_k of the flow at the interval's midpoint (below), so that stiff or unstable dynamics on a coarse
  interval do not stop it; plus the jump of the interpolant at t_{k+1} (the next interval starts from the node, not
  from where the polynomial of interval k ends; the x interpolants of :mod:`.formulations.first_order`
  pass through the nodal x, so theirs is round-off). ``relative_local_error`` divides by the state scale
  w_j = max over the nodes of |y_j| (Betts' w_i, without his "+ 1" that mixes units).
* ``global_error[j, k]`` at the nodes: the local errors carried forward by the linearized flow,

      e_0 = 0,   e_{k+1} = expm(h_k A_k) e_k + delta_k,   A_k = d(qd, f, g) / d(q, qd, x) at the interval midpoint

  (A by complex step of the forward dynamics and of g), the estimate of y_exact(t_k) - y_k for the
  initial value problem with the solution's forces.

Why the state errors and not the absolute residual alone. A formulation's nodal values can be more
accurate than its interpolant between the nodes: Hermite's interpolant has the linear acceleration of
a cubic, so |R| along it is O(h^2) while its nodal state superconverges at O(h^4); the HS cubic leaves
|R| = O(h^3) with fourth-order nodes. The mean |R| then overstates these methods' error by orders
that grow on finer grids. The residual is orthogonal on each interval to the low-degree polynomials
that the flow weights it with, so its *signed* integral through the flow (the local error above)
carries the nodal order, and the propagated global error tracks the true state error for every
formulation (tests/harness/test_error_estimate.py measures this on the oscillator's closed form and on the
double integrator's optimum; tests/harness/test_error_estimate_states.py with first-order states, on
Hager's problem and on the oscillator driven through
:class:`~dynopt_lite.models.activation.ForceActivation`). :meth:`ErrorEstimate.max` is that summary.

Scope: the estimate measures how well the trajectory satisfies the equations of motion with its own
interpolated forces. In an optimal-control problem the forces are unknowns too, and their error
against the continuous optimum (optimality error) is not a residual of the dynamics: Spline's optimum
of the double integrator is an exact trajectory of its piecewise linear control, so its estimate
is at round-off while its state differs from the continuous optimum at O(h^2). Likewise on Hager's
problem the HS estimate is the error of x against the exact response to HS's own control, far below
x's error against the continuous optimum, whose control differs (tests/harness/test_error_estimate_states.py
states the relation).

Round-off: D, S and the end values come from the inverse of the P-point Vandermonde matrix in
monomials (condition number 2.6e4 for P = 7), accurate to about 1e-12; the estimate of a smooth
solution therefore has a floor of a few 1e-11 relative on grids of about a hundred intervals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Gauss-Legendre points per interval
POINTS = 7
#: Newton iterations on the local error equation per interval
ITERATIONS = 3
_COMPLEX_STEP = 1e-30


def _gauss_rule(points: int):
    """Points s in (0, 1), weights, and the differentiation, integration (from 0) and end-value
    matrices of the degree-(points - 1) polynomial through the points."""
    x, w = np.polynomial.legendre.leggauss(points)
    s, w = (x + 1) / 2, w / 2
    powers = np.arange(points)
    vandermonde_inv = np.linalg.inv(s[:, None] ** powers)
    slopes = np.where(powers > 0, powers * s[:, None] ** np.maximum(powers - 1, 0), 0.0)
    integrals = s[:, None] ** (powers + 1) / (powers + 1)
    ends = np.array([0.0, 1.0])[:, None] ** powers
    return s, w, slopes @ vandermonde_inv, integrals @ vandermonde_inv, ends @ vandermonde_inv


@dataclass
class ErrorEstimate:
    """Error estimate of a solution per grid interval (see the module docstring for the equations).

    Attributes
    ----------
    intervals : ndarray (N, 2)
        [t_k, t_{k+1}] of every interval, s.
    residual : ndarray (n, N)
        Mean |R_i| of each equation of motion over each interval, in the equation's units (N, N m).
    equation_scale : ndarray (n,)
        S_i, max over the nodes of |M qdd|_i + |h|_i + |B u|_i, same units.
    kinematic : ndarray (n, N)
        Mean |qd_I - d/dt q_I| over each interval, m/s (or rad/s).
    local_error : ndarray (m, N)
        |delta| at t_{k+1}, m = 2n + nx rows q_1..q_n, qd_1..qd_n, then the first-order states
        x_1..x_nx, in their units.
    global_error : ndarray (m, N + 1)
        Signed estimate of y_exact - y at the nodes, y = (q, qd, x) (row order as ``local_error``).
    state_scale : ndarray (m,)
        w_j = max over the nodes of |y_j| (the tiniest positive float where y_j is zero throughout).
    names : tuple of str
        Row names of the state rows (``q`` names, ``qd`` names with a ``_dot`` suffix, then the
        model's ``state_names``).
    state_residual : ndarray (nx, N)
        Mean |d/dt x_I - g(t, q_I, qd_I, x_I, u_I)| of each first-order state over each interval, in
        x's units per s ((0, N) without first-order states).
    rate_scale : ndarray (nx,)
        G_i = max(max over the nodes of |g_i|, w_i / T), same units as ``state_residual``.
    """

    intervals: np.ndarray
    residual: np.ndarray
    equation_scale: np.ndarray
    kinematic: np.ndarray
    local_error: np.ndarray
    global_error: np.ndarray
    state_scale: np.ndarray
    names: tuple
    state_residual: np.ndarray
    rate_scale: np.ndarray

    @property
    def relative_residual(self) -> np.ndarray:
        """``residual / equation_scale`` (n, N), dimensionless."""
        return self.residual / self.equation_scale[:, None]

    @property
    def relative_state_residual(self) -> np.ndarray:
        """``state_residual / rate_scale`` (nx, N), dimensionless."""
        return self.state_residual / self.rate_scale[:, None]

    @property
    def relative_local_error(self) -> np.ndarray:
        """``local_error / state_scale`` (m, N), dimensionless: Betts' relative local error."""
        return self.local_error / self.state_scale[:, None]

    @property
    def relative_global_error(self) -> np.ndarray:
        """``|global_error| / state_scale`` (m, N + 1), dimensionless."""
        return np.abs(self.global_error) / self.state_scale[:, None]

    @property
    def per_interval(self) -> np.ndarray:
        """The largest relative local error of each interval over the state rows, shape (N,)."""
        return self.relative_local_error.max(axis=0)

    def max(self) -> float:
        """The estimated largest relative state error at the nodes, max_j,k |e_j(t_k)| / w_j."""
        return float(self.relative_global_error.max())

    def worst(self, count: int = 3) -> list[tuple[float, float, str, float]]:
        """The ``count`` intervals of largest relative local error, largest first:
        (t_k, t_{k+1}, state row, relative local error)."""
        rel = self.relative_local_error
        order = np.argsort(-rel.max(axis=0))[:count]
        rows = rel.argmax(axis=0)
        return [
            (float(self.intervals[k, 0]), float(self.intervals[k, 1]), self.names[rows[k]], float(rel[rows[k], k]))
            for k in order
        ]


def _equation_scale(model, t, q, qd, qdd, u, p, x=None) -> np.ndarray:
    """S_i at the nodes from the residual alone (see the module docstring)."""
    zero_acc = np.zeros_like(qdd)
    full = model.equations(t, q, qd, qdd, u, p, x=x)
    no_acc = model.equations(t, q, qd, zero_acc, u, p, x=x)
    if u is not None or x is not None:
        h = model.equations(
            t, q, qd, zero_acc, None if u is None else np.zeros_like(u), p, x=None if x is None else np.zeros_like(x)
        )
    else:
        h = no_acc
    terms = np.abs(full - no_acc) + np.abs(h) + np.abs(h - no_acc)
    scale = np.real(terms).max(axis=1)
    return np.where(scale > 0, scale, np.finfo(float).tiny)


def _rate_scale(model, t, q, qd, x, u, p, state_scale, horizon) -> np.ndarray:
    """The scale of each first-order state's equation at the nodes (see the module docstring)."""
    rates = np.abs(np.real(np.asarray(model.state_derivative(t, q, qd, x, u, p)))).max(axis=1)
    scale = np.maximum(rates, state_scale / horizon)
    return np.where(scale > 0, scale, np.finfo(float).tiny)


def _flow_jacobians(model, t, q, qd, u, p, x=None) -> np.ndarray:
    """A (K, m, m) of the state (q, qd, x)' = (qd, f(t, q, qd, x, u), g(t, q, qd, x, u)) at the points t,
    m = 2 n + nx, by complex step of f and g (x None: a model without first-order states, m = 2 n)."""
    n, K = q.shape
    nx = 0 if x is None else x.shape[0]
    A = np.zeros((K, 2 * n + nx, 2 * n + nx))
    A[:, np.arange(n), n + np.arange(n)] = 1.0
    real = (q + 0j, qd + 0j) + (() if x is None else (x + 0j,))
    for block, size in enumerate((n, n, nx)):
        for j in range(size):
            moved = list(real)
            step = np.zeros((size, 1), dtype=complex)
            step[j] = 1j * _COMPLEX_STEP
            moved[block] = moved[block] + step
            column = block * n + j
            if n:
                acc = model.solve_accelerations(t, *moved[:2], u, p, x=None if x is None else moved[2])
                A[:, n : 2 * n, column] = np.imag(acc).T / _COMPLEX_STEP
            if nx:
                rates = np.asarray(model.state_derivative(t, *moved[:2], moved[2], u, p))
                A[:, 2 * n :, column] = np.imag(rates).T / _COMPLEX_STEP
    return A


def _exponentials(blocks: np.ndarray, terms: int = 12) -> np.ndarray:
    """expm of every (m, m) block of a stack (K, m, m): scaling by 2^-j to norm <= 1/2, the Taylor
    series to ``terms`` terms (truncation below 1e-16 relative) and j squarings, all batched."""
    norm = np.abs(blocks).sum(axis=1).max() if blocks.size else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = blocks / 2.0**squarings
    result = np.broadcast_to(np.eye(blocks.shape[-1]), blocks.shape).copy()
    term = result.copy()
    for j in range(1, terms + 1):
        term = term @ scaled / j
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def estimate_error(solution, points: int = POINTS, iterations: int = ITERATIONS) -> ErrorEstimate:
    """The :class:`ErrorEstimate` of a Solution along its interpolant (see the module docstring).

    Parameters
    ----------
    solution : Solution
        With ``interpolant`` set (every formulation's solve sets it).
    points : int
        Gauss-Legendre points per interval (>= 4).
    iterations : int
        Newton iterations on the local error equation (>= 1; one is exact for a linear model with
        constant coefficients).
    """
    from .validation import check_int

    points = check_int("points (Gauss-Legendre points per interval)", points, 4)
    iterations = check_int("iterations (Newton iterations on the local error equation)", iterations, 1)
    if solution.interpolant is None:
        raise ValueError("error_estimate needs the solution's interpolant; this Solution has none")
    problem, model = solution.problem, solution.problem.model
    p = problem.parameters(solution.design_vector)
    t = np.asarray(solution.t, dtype=float)
    h = np.diff(t)
    n, nx, N = model.n, model.nx, h.size
    m = 2 * n + nx
    s, w, D, S, E = _gauss_rule(points)
    tq = (t[:-1, None] + h[:, None] * s[None, :]).ravel()
    q, qd, qdd, u = (np.real(np.asarray(v)) if v is not None else None for v in solution.interpolant(tq))
    x_I = np.real(np.asarray(solution.states(tq))) if nx else None

    def per_interval(block):
        return block.reshape(block.shape[0], N, points)

    def mean(block):
        return per_interval(block) @ w

    residual = mean(np.abs(np.real(model.equations(tq, q, qd, qdd, u, p, x=x_I))))
    q_slope = per_interval(q) @ D.T / h[None, :, None]
    qd_slope = per_interval(qd) @ D.T / h[None, :, None]
    kinematic = np.abs(per_interval(qd) - q_slope) @ w
    values, slopes = [per_interval(q), per_interval(qd)], [q_slope, qd_slope]
    if nx:
        x_slope = per_interval(x_I) @ D.T / h[None, :, None]
        rates_I = np.real(np.asarray(model.state_derivative(tq, q, qd, x_I, u, p)))
        state_residual = np.abs(x_slope - per_interval(rates_I)) @ w
        values.append(per_interval(x_I))
        slopes.append(x_slope)
    else:
        state_residual = np.zeros((0, N))

    # local error: Newton's method on delta = h F(delta) S^T (implicit collocation of the local error
    # equation on the Gauss points), the Jacobian at the interval midpoint, every interval at once
    x = np.vstack(values)
    slope = np.vstack(slopes)
    t_mid = (t[:-1] + t[1:]) / 2
    q_m, qd_m, _, u_m = (np.real(np.asarray(v)) if v is not None else None for v in solution.interpolant(t_mid))
    x_m = np.real(np.asarray(solution.states(t_mid))) if nx else None
    A = _flow_jacobians(model, t_mid, q_m, qd_m, u_m, p, x_m)  # (N, m, m), for Newton and the propagation

    def rate(delta):
        """F(delta) = (qd_I + delta_qd, f(y_I + delta), g(y_I + delta)) - d/dt y_I on the points, (m, N, P)."""
        moved = (x + delta).reshape(m, -1)
        q_d, qd_d = moved[:n], moved[n : 2 * n]
        x_d = moved[2 * n :] if nx else None
        acc = np.real(np.asarray(model.solve_accelerations(tq, q_d, qd_d, u, p, x=x_d)))
        blocks = [qd_d.reshape(n, N, points), per_interval(acc)]
        if nx:
            blocks.append(per_interval(np.real(np.asarray(model.state_derivative(tq, q_d, qd_d, x_d, u, p)))))
        return np.vstack(blocks) - slope

    # the Newton matrix I - h_k (S kron A_k) decouples in the eigenvectors of S = V diag(lambda) V^-1:
    # the step X (m, P) of an interval solves X - h A X S^T = R, i.e. (I - h lambda_c A) y_c = (R V^-T)_c
    # for every point c, and X = Y V^T
    eigenvalues, V = np.linalg.eig(S)
    V_inv_T = np.linalg.inv(V).T
    matrices = np.eye(m) - (h[:, None] * eigenvalues[None, :])[:, :, None, None] * A[:, None]
    delta = np.zeros((m, N, points))
    for _ in range(iterations):
        defect = delta - rate(delta) @ S.T * h[None, :, None]
        rhs = (defect @ V_inv_T).transpose(1, 2, 0)[..., None]  # (N, P, m, 1)
        Y = np.linalg.solve(matrices, rhs)[..., 0].transpose(2, 0, 1)  # (m, N, P)
        delta = delta - np.real(Y @ V.T)
    local = rate(delta) @ w * h[None, :]
    # the jump of the interpolant at each node (end of interval k against the start of k + 1, or the
    # last node's value)
    ends = x @ E.T  # (m, N, 2): s = 0 and s = 1
    x_nodes = np.asarray(solution.x, dtype=float) if nx else None
    nodal = np.vstack([solution.q, solution.qd] + ([x_nodes] if nx else []))
    local[:, :-1] += ends[:, :-1, 1] - ends[:, 1:, 0]
    local[:, -1] += ends[:, -1, 1] - nodal[:, -1]

    transition = _exponentials(h[:, None, None] * A)
    global_error = np.zeros((m, N + 1))
    for k in range(N):
        global_error[:, k + 1] = transition[k] @ global_error[:, k] + local[:, k]

    state_scale = np.abs(nodal).max(axis=1)
    state_scale = np.where(state_scale > 0, state_scale, np.finfo(float).tiny)
    names = tuple(model.coordinate_names) + tuple(f"{c}_dot" for c in model.coordinate_names)
    names += tuple(model.state_names)
    if nx:
        rate_scale = _rate_scale(
            model, t, solution.q, solution.qd, x_nodes, solution.u, p, state_scale[2 * n :], t[-1] - t[0]
        )
    else:
        rate_scale = np.zeros(0)
    return ErrorEstimate(
        intervals=np.column_stack([t[:-1], t[1:]]),
        residual=residual,
        equation_scale=_equation_scale(model, t, solution.q, solution.qd, solution.qdd, solution.u, p, x_nodes),
        kinematic=kinematic,
        local_error=np.abs(local),
        global_error=global_error,
        state_scale=state_scale,
        names=names,
        state_residual=state_residual,
        rate_scale=rate_scale,
    )
