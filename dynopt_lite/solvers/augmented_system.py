"""The projections of SciPy's ``trust-constr`` by a fill-reducing factorization of its augmented system.

Each iteration of ``trust-constr`` (its equality-constrained SQP, also inside the barrier method)
projects vectors onto the null space of the constraint Jacobian ``A`` (m x n) of its subproblem, and
estimates multipliers, by solving systems with the augmented matrix

    K = [[I, A^T], [A, 0]].

SciPy's default for sparse ``A`` (``factorization_method="AugmentedSystem"``) factorizes ``K`` by SuperLU
with a column ordering for unsymmetric matrices (COLAMD) and partial pivoting. On the simultaneous
formulations ``A`` has a few dense columns (the design variables and the peak bound touch every grid
point) next to banded blocks, and that ordering fills the factors with millions of entries: the
factorization, not the derivatives, then dominates an iteration (benchmarks/README.md measures both).

This module solves the same systems differently:

* ``K`` is regularized to the quasi-definite ``K_delta = [[I, A^T], [A, -delta I]]``, which has an
  ``L D L^T`` factorization in *every* symmetric ordering, so the ordering can be chosen for fill alone;
* the ordering is approximate minimum degree on the symmetric pattern (CasADi's ``Sparsity.amd``), which
  eliminates the dense columns last;
* SuperLU factorizes the permuted ``K_delta`` with that ordering kept and diagonal pivots
  (``permc_spec="NATURAL"``, ``diag_pivot_thresh=0``);
* every solve is refined against the exact ``K`` until its residual stops falling (a few steps), so the
  regularization changes the solves only by round-off when ``A`` has full row rank; when it does not,
  the solves are those of the regularized system (no exception, as in IPOPT's ``delta_c``).

:func:`using_projections` installs :func:`augmented_system_projections` in SciPy's private module for the
duration of one solve (SciPy's function keeps the same signature and returns the same three
operators).
"""
from __future__ import annotations

from contextlib import contextmanager

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: regularization of the (2, 2) block, against the unit (1, 1) block. Refinement converges with the factor
#: delta / (delta + sigma_min(A)^2) per step: small enough for the ill-conditioned Jacobians near a
#: barrier method's end (slack columns going to zero), large enough for stable diagonal pivots
REGULARIZATION = 1e-12
#: at most this many refinement steps per solve (each one solve with the factors)
MAX_REFINEMENT = 8


class QuasiDefiniteAugmentedSystem:
    """Solver for ``[[I, A^T], [A, 0]] x = b`` by an AMD-ordered factorization of the regularized matrix.

    Parameters
    ----------
    A : sparse (m, n)
    """

    def __init__(self, A):
        A = sp.csc_matrix(A)
        m, n = A.shape
        self.n, self.m = n, m
        self.K = sp.block_array([[sp.eye_array(n), A.T], [A, None]], format="csc")
        regularized = (self.K - sp.diags_array(np.r_[np.zeros(n), np.full(m, REGULARIZATION)])).tocsc()
        regularized.sort_indices()
        size = n + m
        pattern = ca.Sparsity(size, size, regularized.indptr.tolist(), regularized.indices.tolist())
        self.order = np.array(pattern.amd(), dtype=np.int64)
        permuted = regularized[self.order][:, self.order].tocsc()
        self.lu = spla.splu(permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})

    def _solve_regularized(self, rhs):
        x = np.empty_like(rhs)
        x[self.order] = self.lu.solve(rhs[self.order])
        return x

    def solve(self, rhs) -> np.ndarray:
        """The solution of the exact (unregularized) system, by iterative refinement."""
        rhs = np.asarray(rhs, dtype=float)
        x = self._solve_regularized(rhs)
        residual = rhs - self.K @ x
        norm = np.linalg.norm(residual, np.inf)
        for _ in range(MAX_REFINEMENT):
            if not np.isfinite(norm) or norm <= 1e-15 * max(np.linalg.norm(rhs, np.inf), 1.0):
                break
            step = self._solve_regularized(residual)
            candidate = x + step
            candidate_residual = rhs - self.K @ candidate
            candidate_norm = np.linalg.norm(candidate_residual, np.inf)
            if not candidate_norm < 0.9 * norm:     # stalled at round-off
                break
            x, residual, norm = candidate, candidate_residual, candidate_norm
        return x


def augmented_system_projections(A, m, n, orth_tol, max_refin, tol):
    """The null-space, least-squares and row-space operators of SciPy's
    ``scipy.optimize._trustregion_constr.projections.augmented_system_projections`` (same signature,
    same systems), solved by :class:`QuasiDefiniteAugmentedSystem`. ``orth_tol``, ``max_refin`` and
    ``tol`` are accepted for the signature; the refinement of :meth:`QuasiDefiniteAugmentedSystem.solve`
    replaces SciPy's."""
    system = QuasiDefiniteAugmentedSystem(A)

    def null_space(x):
        # [I A^T; A 0] [z; aux] = [x; 0]: z = x - A^T (A A^T)^-1 A x
        return system.solve(np.concatenate([x, np.zeros(m)]))[:n]

    def least_squares(x):
        # [I A^T; A 0] [aux; z] = [x; 0]: z = (A A^T)^-1 A x
        return system.solve(np.concatenate([x, np.zeros(m)]))[n:n + m]

    def row_space(x):
        # [I A^T; A 0] [z; aux] = [0; x]: z = A^T (A A^T)^-1 x
        return system.solve(np.concatenate([np.zeros(n), x]))[:n]

    return null_space, least_squares, row_space


@contextmanager
def using_projections():
    """Within the block, SciPy's trust-constr factorizes its sparse augmented systems by
    :func:`augmented_system_projections`; SciPy's own function is restored on exit. If the installed
    SciPy has no such private function, nothing is replaced."""
    try:
        from scipy.optimize._trustregion_constr import projections as module
    except ImportError:
        module = None
    original = getattr(module, "augmented_system_projections", None)
    if original is None:
        yield False
        return
    module.augmented_system_projections = augmented_system_projections
    try:
        yield True
    finally:
        module.augmented_system_projections = original
