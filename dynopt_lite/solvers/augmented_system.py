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

:func:`using_projections` installs a :class:`Projections` in SciPy's private module for the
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
MAX_REFINEMENT = 10


class AugmentedStructure:
    """The ordering and permuted pattern of ``K_delta`` for one sparsity pattern of ``A`` (m x n, CSC with
    sorted indices); trust-constr's Jacobians keep their pattern from iteration to iteration, so this is
    computed once per solve and :meth:`factorize` only places the values.

    Parameters
    ----------
    A : scipy.sparse.csc_matrix with sorted indices
    """

    def __init__(self, A):
        m, n = A.shape
        size = n + m
        a_rows, a_cols = A.indices, np.repeat(np.arange(n), np.diff(A.indptr))
        entries = np.arange(A.nnz)
        # entries of K_delta: identity, A (block (2, 1)), A^T (block (1, 2)), -delta I; source: index into
        # A.data, or IDENTITY / REGULARIZED
        rows = np.concatenate([np.arange(n), n + a_rows, a_cols, n + np.arange(m)])
        cols = np.concatenate([np.arange(n), a_cols, n + a_rows, n + np.arange(m)])
        source = np.concatenate([np.full(n, _IDENTITY), entries, entries, np.full(m, _REGULARIZED)])
        by_column = np.lexsort((rows, cols))
        indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=size))])
        pattern = ca.Sparsity(size, size, indptr.tolist(), rows[by_column].tolist())
        self.order = np.array(pattern.amd(), dtype=np.int64)
        position = np.empty(size, dtype=np.int64)
        position[self.order] = np.arange(size)
        p_rows, p_cols = position[rows], position[cols]
        permuted = np.lexsort((p_rows, p_cols))
        self.indices = p_rows[permuted]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(p_cols, minlength=size))])
        self.source = source[permuted]
        self.from_a = self.source >= 0
        self.shape = (size, size)
        self.n, self.m = n, m

    def factorize(self, A) -> QuasiDefiniteAugmentedSystem:
        return QuasiDefiniteAugmentedSystem(A, self)


_IDENTITY, _REGULARIZED = -1, -2


def _pattern_key(A) -> tuple:
    return A.shape, A.indptr.tobytes(), A.indices.tobytes()


class QuasiDefiniteAugmentedSystem:
    """Solver for ``[[I, A^T], [A, 0]] x = b`` by an AMD-ordered factorization of the regularized matrix.

    Parameters
    ----------
    A : scipy.sparse.csc_matrix with sorted indices (m, n)
    structure : AugmentedStructure, optional
        Of A's pattern (computed when not given).
    """

    def __init__(self, A, structure: AugmentedStructure | None = None):
        structure = AugmentedStructure(A) if structure is None else structure
        self.n, self.m, self.order = structure.n, structure.m, structure.order
        self.A, self.AT = sp.csr_matrix(A), sp.csr_matrix(A.T)
        #: size of K's entries, for the round-off level of a residual
        self.scale = max(1.0, float(np.max(np.abs(A.data), initial=0.0)))
        data = np.where(structure.source == _IDENTITY, 1.0, -REGULARIZATION)
        data[structure.from_a] = A.data[structure.source[structure.from_a]]
        permuted = sp.csc_matrix((data, structure.indices, structure.indptr), shape=structure.shape)
        self.lu = spla.splu(permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})

    def _solve_regularized(self, rhs):
        x = np.empty_like(rhs)
        x[self.order] = self.lu.solve(rhs[self.order])
        return x

    def _residual(self, rhs, x):
        """rhs - K x with the exact K = [[I, A^T], [A, 0]]."""
        n = self.n
        return rhs - np.concatenate([x[:n] + self.AT @ x[n:], self.A @ x[:n]])

    def solve(self, rhs) -> np.ndarray:
        """The solution of the exact (unregularized) system, by iterative refinement: until the residual
        is at round-off (backward error of order 1e-14), or stops falling."""
        rhs = np.asarray(rhs, dtype=float)
        x = self._solve_regularized(rhs)
        residual = self._residual(rhs, x)
        norm = np.linalg.norm(residual, np.inf)
        for _ in range(MAX_REFINEMENT):
            round_off = 1e-14 * (np.linalg.norm(rhs, np.inf) + self.scale * np.linalg.norm(x, np.inf))
            if not np.isfinite(norm) or norm <= round_off:
                break
            candidate = x + self._solve_regularized(residual)
            candidate_residual = self._residual(rhs, candidate)
            candidate_norm = np.linalg.norm(candidate_residual, np.inf)
            if not candidate_norm < 0.9 * norm:  # no longer converging
                break
            x, residual, norm = candidate, candidate_residual, candidate_norm
        return x


class Projections:
    """SciPy's ``augmented_system_projections(A, m, n, orth_tol, max_refin, tol)`` (same signature, same
    three operators: null space, least squares, row space), solved by
    :class:`QuasiDefiniteAugmentedSystem`; keeps the :class:`AugmentedStructure` of the last pattern.
    ``orth_tol``, ``max_refin`` and ``tol`` are accepted for the signature: the refinement of
    :meth:`QuasiDefiniteAugmentedSystem.solve` replaces SciPy's."""

    def __init__(self):
        self._structure = (None, None)
        self.factorizations = 0

    def __call__(self, A, m, n, orth_tol, max_refin, tol):
        A = sp.csc_matrix(A, dtype=float)
        A.sort_indices()
        key = _pattern_key(A)
        if self._structure[0] != key:
            self._structure = (key, AugmentedStructure(A))
        system = self._structure[1].factorize(A)
        self.factorizations += 1

        def null_space(x):
            # [I A^T; A 0] [z; aux] = [x; 0]: z = x - A^T (A A^T)^-1 A x
            return system.solve(np.concatenate([x, np.zeros(m)]))[:n]

        def least_squares(x):
            # [I A^T; A 0] [aux; z] = [x; 0]: z = (A A^T)^-1 A x
            return system.solve(np.concatenate([x, np.zeros(m)]))[n : n + m]

        def row_space(x):
            # [I A^T; A 0] [z; aux] = [0; x]: z = A^T (A A^T)^-1 x
            return system.solve(np.concatenate([np.zeros(n), x]))[:n]

        return null_space, least_squares, row_space


@contextmanager
def using_projections():
    """Within the block, SciPy's trust-constr factorizes its sparse augmented systems by a
    :class:`Projections` (yielded; None if the installed SciPy has no such private function, and then
    nothing is replaced); SciPy's own function is restored on exit."""
    try:
        from scipy.optimize._trustregion_constr import projections as module
    except ImportError:
        module = None
    original = getattr(module, "augmented_system_projections", None)
    if original is None:
        yield None
        return
    projections = Projections()
    module.augmented_system_projections = projections
    try:
        yield projections
    finally:
        module.augmented_system_projections = original
