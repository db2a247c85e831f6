"""Step 2 of the SQP: the KKT matrix, its inertia and the regularized Hessian.

The KKT matrix of the working set W (the equality rows and the inequality rows active in the last QP),

    K = [[H + delta I, A'], [A, -D]],   D_i = 1e-10 for rows i in W, 1e10 for the others,

is assembled by indexing into the nonzeros of H, A and D (:class:`KKTPattern`: one sparsity for every
iteration). Its inertia is counted from the pivots of CasADi's sparse LDL' factorization
(:class:`InertiaTest`); :func:`regularized_hessian` takes the smallest delta of a geometric sequence
for which K has n positive and m negative eigenvalues. CasADi's LDL' prints a warning on stderr for
every zero pivot; a zero pivot is an expected answer of the inertia test, so that one warning is
dropped (:func:`zero_pivots_quiet`).
"""

from __future__ import annotations

import contextlib
import io
import sys
import time

import casadi as ca
import numpy as np

#: D_i of the working set's rows and of the other rows in the KKT matrix of the inertia test
WORKING_ROW, OTHER_ROW = 1e-10, 1e10


@contextlib.contextmanager
def zero_pivots_quiet():
    """Drop CasADi's warning "LDL factorization has zeros in D" (printed on stderr for every singular
    matrix, which CasADi's ldl has no option to silence): in the inertia check a zero pivot is an
    expected answer (a singular K fails the test), and the working-set step checks its own result.
    Any other output on stderr passes through."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            yield
    finally:
        lines = captured.getvalue().splitlines(True)
        other = [line for line in lines if "LDL factorization has zeros in D" not in line]
        if other:
            sys.stderr.write("".join(other))


class KKTPattern:
    """The sparsity of [[H, A'], [A, D]] for a Hessian sparsity with a structural diagonal, a Jacobian
    sparsity and m rows, and where each of its nonzeros comes from in [H's nonzeros, A's nonzeros, D],
    so that :meth:`assemble` builds the matrix by indexing instead of concatenating matrices."""

    def __init__(self, hess_sparsity: ca.Sparsity, jac_sparsity: ca.Sparsity, m: int):
        ones = ca.DM.ones
        self.sparsity = ca.blockcat(
            [[ones(hess_sparsity), ones(jac_sparsity.T)], [ones(jac_sparsity), ca.DM.eye(m)]]
        ).sparsity()
        nh, nj = hess_sparsity.nnz(), jac_sparsity.nnz()
        marker_h = ca.DM(hess_sparsity, np.arange(1, nh + 1, dtype=float))
        marker_a = ca.DM(jac_sparsity, np.arange(nh + 1, nh + nj + 1, dtype=float))
        marker_d = ca.DM(ca.Sparsity.diag(m), np.arange(nh + nj + 1, nh + nj + m + 1, dtype=float))
        marker = ca.blockcat([[marker_h, marker_a.T], [marker_a, marker_d]])
        assert marker.sparsity() == self.sparsity
        #: index into [H's nonzeros, A's nonzeros, D] of every nonzero of the KKT matrix
        self.source = np.array(marker.nonzeros()).astype(int) - 1
        #: positions of the Hessian's diagonal among its nonzeros
        self.hess_diagonal = np.array(ca.diag(marker_h).nonzeros()).astype(int) - 1
        assert self.hess_diagonal.size == hess_sparsity.size1()  # the Hessian's diagonal is structural

    def assemble(self, H, A, D, diagonal=None) -> ca.DM:
        """The KKT matrix [[H + diag(diagonal), A'], [A, -diag(D)]] with :attr:`sparsity`."""
        h = np.array(H.nonzeros())
        if diagonal is not None:
            h[self.hess_diagonal] += diagonal
        values = np.concatenate([h, np.array(A.nonzeros()), -np.asarray(D, dtype=float)])
        return ca.DM(self.sparsity, values[self.source])


class InertiaTest:
    """Whether a KKT matrix of a problem's :attr:`kkt_sparsity` has n positive and m negative eigenvalues
    (no zero one), by the pivots of one sparse LDL' factorization (the symbolic part done once); its
    time is added to ``timing["regularization"]``."""

    def __init__(self, problem, timing: dict):
        self.n, self.m, self.timing = problem.n, problem.m, timing
        self.ldl = ca.Linsol("sqp_kkt_ldl", "ldl", problem.kkt_sparsity)
        self.factorized = False

    def __call__(self, K) -> bool:
        start = time.perf_counter()
        if not self.factorized:
            self.ldl.sfact(K)  # the symbolic factorization: once, the sparsity never changes
            self.factorized = True
        try:
            with zero_pivots_quiet():
                self.ldl.nfact(K)
            right = self.ldl.neig(K) == self.m and self.ldl.rank(K) == self.n + self.m
        except RuntimeError:
            right = False
        self.timing["regularization"] += time.perf_counter() - start
        return right


def working_weights(working):
    """D of the KKT matrix of the inertia test: rows of the working set are its constraints, the others
    are weighted off by a large diagonal (their Schur complement A_i' A_i / 1e10 is negligible)."""
    return np.where(working, WORKING_ROW, OTHER_ROW)


def regularized_hessian(problem, has_inertia, options, y, lam_g, A, working, first_delta):
    """(delta, H + delta I) for the smallest delta in first_delta, 10 first_delta, ... (0, delta_min, ...
    if first_delta is 0) that gives the KKT matrix of the working set ``working`` (a mask of the rows)
    the inertia (n, m, 0); (None, None) if none up to ``options.delta_max`` does.

    ``problem`` is a :class:`dynopt_lite.solvers.sqp.problem.ScaledNLP`, ``has_inertia`` an
    :class:`InertiaTest` of it.
    """
    candidates = [0.0] if first_delta == 0.0 else []
    delta = max(first_delta, options.delta_min)
    while delta <= options.delta_max:
        candidates.append(delta)
        delta *= 10
    weights = working_weights(working)
    for delta in candidates:
        H = problem.hessian(y, problem.params, lam_g, delta)
        if has_inertia(problem.kkt(H, A, weights)):
            return delta, H
    return None, None
