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
* every solve is refined against the exact ``K`` until its backward error, block by block (see
  :meth:`QuasiDefiniteAugmentedSystem.backward_error`), is at a target (SciPy's ``orth_tol`` during a
  solve) or stops falling, so the regularization changes the solves only that much when ``A`` is well
  conditioned;
* when refinement stalls above :data:`ACCEPTED_BACKWARD_ERROR` (an ill-conditioned ``A``, whose small
  singular values make refinement converge slowly, or diagonal pivots that grew), ``K`` is factorized
  once more as SciPy does (SuperLU, COLAMD, partial pivoting) and that solve is refined the same way;
  the better of the two solves is returned. When ``K`` is exactly singular (``A`` without full row
  rank) the regularized solves stand (no exception, as in IPOPT's ``delta_c``).

The second block row of ``K`` is ``A z = b_2``: a null-space projection ``z`` is orthogonal to the rows
of ``A`` only as far as that block's residual is small relative to ``|A| |z|``. Measuring the residual
against the whole solution instead (whose multiplier part grows like ``1 / sigma_min(A)^2`` when
``A`` is ill-conditioned) would accept projections that are not orthogonal, and the projected CG of
``trust-constr`` then stalls.

:func:`using_projections` installs a :class:`Projections` in SciPy's private module for the
duration of one solve (SciPy's function keeps the same signature and returns the same three
operators).
"""

from __future__ import annotations

import time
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
#: refinement stops at this backward error unless the caller sets another target (the projections use
#: SciPy's ``orth_tol``, the orthogonality it demands of a null-space projection)
ROUND_OFF = 1e-14
#: a solve whose refinement stalls above this backward error is done again with a pivoted factorization
ACCEPTED_BACKWARD_ERROR = 1e-10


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

    def factorize(self, A, counts: dict | None = None, target: float = ROUND_OFF) -> QuasiDefiniteAugmentedSystem:
        return QuasiDefiniteAugmentedSystem(A, self, counts, target)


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
    counts : dict, optional
        Where the pivoted factorizations and the solves that used them are counted (keys
        ``"pivoted_factorizations"``, ``"pivoted_solves"``); a dict of its own when not given.
    target : float
        Backward error at which refinement stops (default :data:`ROUND_OFF`).
    """

    def __init__(
        self, A, structure: AugmentedStructure | None = None, counts: dict | None = None, target: float = ROUND_OFF
    ):
        structure = AugmentedStructure(A) if structure is None else structure
        self.n, self.m, self.order = structure.n, structure.m, structure.order
        self.A, self.AT = sp.csr_matrix(A), sp.csr_matrix(A.T)
        #: |A| (infinity norm: largest absolute row sum), for the backward error of the constraint block
        self.norm_a = float(np.max(np.asarray(abs(self.A).sum(axis=1)).ravel(), initial=0.0))
        #: SciPy's pivoted factorization of the exact K, made when a solve needs it (False: K singular)
        self._pivoted = None
        #: ``"pivoted_factorizations"`` and ``"pivoted_solves"`` (solves that needed them), counted in this
        #: dict (shared by the systems of one solve when given)
        self.counts = {"pivoted_factorizations": 0, "pivoted_solves": 0} if counts is None else counts
        #: backward error at which refinement stops
        self.target = float(target)
        data = np.where(structure.source == _IDENTITY, 1.0, -REGULARIZATION)
        data[structure.from_a] = A.data[structure.source[structure.from_a]]
        permuted = sp.csc_matrix((data, structure.indices, structure.indptr), shape=structure.shape)
        self.lu = spla.splu(permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})

    def _solve_regularized(self, rhs):
        x = np.empty_like(rhs)
        x[self.order] = self.lu.solve(rhs[self.order])
        return x

    def _residual(self, rhs, x):
        """rhs - K x with the exact K = [[I, A^T], [A, 0]], and the product A^T x_2."""
        n = self.n
        at_aux = self.AT @ x[n:]
        return rhs - np.concatenate([x[:n] + at_aux, self.A @ x[:n]]), at_aux

    def backward_error(self, rhs, x, residual=None, at_aux=None) -> float:
        """Largest normwise backward error of the two block rows of ``K x = rhs``:
        ``|r_1| / (|b_1| + |z| + |A^T aux|)`` and ``|r_2| / (|b_2| + |A| |z|)`` (infinity norms,
        ``x = (z, aux)``), so that the constraint block is judged against the size of ``A z``, not
        against the size of the multipliers."""
        if residual is None:
            residual, at_aux = self._residual(rhs, x)
        n, norm = self.n, lambda v: np.linalg.norm(v, np.inf) if v.size else 0.0
        z = norm(x[:n])
        first = norm(residual[:n]) / max(norm(rhs[:n]) + z + norm(at_aux), _TINY)
        second = norm(residual[n:]) / max(norm(rhs[n:]) + self.norm_a * z, _TINY)
        return max(first, second)

    def _refined(self, rhs, solve):
        """(x, backward error): ``solve(rhs)`` refined against the exact K until its backward error is at
        ``target`` or stops falling (at most :data:`MAX_REFINEMENT` steps)."""
        x = solve(rhs)
        residual, at_aux = self._residual(rhs, x)
        error = self.backward_error(rhs, x, residual, at_aux)
        for _ in range(MAX_REFINEMENT):
            if not np.isfinite(error) or error <= self.target:
                break
            candidate = x + solve(residual)
            candidate_residual, candidate_at_aux = self._residual(rhs, candidate)
            candidate_error = self.backward_error(rhs, candidate, candidate_residual, candidate_at_aux)
            if not candidate_error < 0.9 * error:  # no longer converging
                break
            x, residual, error = candidate, candidate_residual, candidate_error
        return x, error

    def _pivoted_solve(self):
        """The solve of SciPy's factorization of the exact K (COLAMD, partial pivoting), made on first
        use; None when K is exactly singular."""
        if self._pivoted is None:
            n = self.n
            K = sp.block_array([[sp.eye_array(n), self.AT], [self.A, None]], format="csc")
            try:
                self._pivoted = spla.splu(K).solve
            except RuntimeError:  # exactly singular: A without full row rank
                self._pivoted = False
            self.counts["pivoted_factorizations"] = self.counts.get("pivoted_factorizations", 0) + 1
        return self._pivoted or None

    def solve(self, rhs) -> np.ndarray:
        """The solution of the exact (unregularized) system: the regularized factors' solve refined
        (:meth:`_refined`), or, where that stalls above :data:`ACCEPTED_BACKWARD_ERROR`, the pivoted
        factorization's refined solve if it is better."""
        rhs = np.asarray(rhs, dtype=float)
        x, error = self._refined(rhs, self._solve_regularized)
        if not error <= ACCEPTED_BACKWARD_ERROR:
            pivoted = self._pivoted_solve()
            if pivoted is not None:
                self.counts["pivoted_solves"] = self.counts.get("pivoted_solves", 0) + 1
                y, pivoted_error = self._refined(rhs, pivoted)
                if pivoted_error < error or not np.isfinite(error):
                    x = y
        return x


_TINY = np.finfo(float).tiny


class Projections:
    """SciPy's ``augmented_system_projections(A, m, n, orth_tol, max_refin, tol)`` (same signature, same
    three operators: null space, least squares, row space), solved by
    :class:`QuasiDefiniteAugmentedSystem`; keeps the :class:`AugmentedStructure` of the last pattern.
    The refinement of :meth:`QuasiDefiniteAugmentedSystem.solve` replaces SciPy's: it stops at the
    backward error ``orth_tol`` (SciPy's orthogonality demand on a null-space projection, applied to every
    solve); ``max_refin`` and ``tol`` are accepted for the signature."""

    def __init__(self):
        self._structure = (None, None)
        self.factorizations = 0
        #: over the solve: pivoted factorizations made and solves that used them (see the module docstring)
        self.counts = {"pivoted_factorizations": 0, "pivoted_solves": 0}
        #: over the solve: seconds in the calls (pattern analysis and factorization) and in the solves
        #: with the factors, and the number of solves
        self.seconds = {"factorization": 0.0, "augmented_solves": 0.0}
        self.solves = 0

    def __call__(self, A, m, n, orth_tol, max_refin, tol):
        start = time.perf_counter()
        try:
            return self._operators(A, m, n, orth_tol)
        finally:
            self.seconds["factorization"] += time.perf_counter() - start

    def _timed_solve(self, system, rhs):
        start = time.perf_counter()
        try:
            return system.solve(rhs)
        finally:
            self.solves += 1
            self.seconds["augmented_solves"] += time.perf_counter() - start

    def _operators(self, A, m, n, orth_tol):
        A = sp.csc_matrix(A, dtype=float)
        A.sort_indices()
        key = _pattern_key(A)
        if self._structure[0] != key:
            self._structure = (key, AugmentedStructure(A))
        # refined to SciPy's orthogonality tolerance (never tighter than round-off, never looser than
        # the backward error accepted before the pivoted fallback)
        target = min(max(float(orth_tol), ROUND_OFF), ACCEPTED_BACKWARD_ERROR)
        system = self._structure[1].factorize(A, self.counts, target)
        self.factorizations += 1

        def null_space(x):
            # [I A^T; A 0] [z; aux] = [x; 0]: z = x - A^T (A A^T)^-1 A x
            return self._timed_solve(system, np.concatenate([x, np.zeros(m)]))[:n]

        def least_squares(x):
            # [I A^T; A 0] [aux; z] = [x; 0]: z = (A A^T)^-1 A x
            return self._timed_solve(system, np.concatenate([x, np.zeros(m)]))[n : n + m]

        def row_space(x):
            # [I A^T; A 0] [z; aux] = [0; x]: z = A^T (A A^T)^-1 x
            return self._timed_solve(system, np.concatenate([np.zeros(n), x]))[:n]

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
