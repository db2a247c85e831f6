"""The augmented-system solves of the SciPy path on ill-conditioned and rank-deficient Jacobians.

The regularized, AMD-ordered factorization (:mod:`dynopt_lite.solvers.augmented_system`) is refined
against the exact matrix; when refinement stalls (a Jacobian with a tiny singular value) the solve is
done again with SciPy's pivoted factorization. Checked: the stall is detected (the regularized solve
alone stays above the accepted backward error), the fallback's solve is accurate and its null-space
projection orthogonal to the rows of A, well-conditioned Jacobians never pay for a pivoted
factorization, and an exactly singular system returns the regularized solve without an exception.
"""

import numpy as np
import scipy.sparse as sp

from dynopt_lite.solvers.augmented_system import (
    ACCEPTED_BACKWARD_ERROR,
    Projections,
    QuasiDefiniteAugmentedSystem,
)


def _jacobian(m, n, dense, seed, dependent=None):
    """A sparse (m, n) Jacobian with ``dense`` columns touching every row; with ``dependent`` the last
    row is the first plus ``dependent`` times a random row (0: exactly dependent)."""
    rng = np.random.default_rng(seed)
    A = sp.random(m, n, density=3.0 / n, random_state=seed, format="lil")
    A[np.arange(m), np.arange(m)] = 1.0 + rng.random(m)
    A[:, n - dense :] = rng.standard_normal((m, dense))
    A = sp.csr_matrix(A)
    if dependent is not None:
        last = A[0].toarray().ravel() + dependent * rng.standard_normal(n)
        A = sp.vstack([A[:-1], sp.csr_matrix(last)])
    return sp.csc_matrix(A)


def _exact(A):
    m, n = A.shape
    return sp.block_array([[sp.eye_array(n), A.T], [A, None]], format="csc")


def test_a_stalled_refinement_falls_back_to_the_pivoted_factorization():
    m, n = 80, 120
    A = _jacobian(m, n, 3, seed=11, dependent=1e-8)
    assert np.linalg.svd(A.toarray(), compute_uv=False)[-1] < 1e-7
    system = QuasiDefiniteAugmentedSystem(A)
    rhs = np.concatenate([np.random.default_rng(12).standard_normal(n), np.zeros(m)])
    _, regularized_error = system._refined(rhs, system._solve_regularized)
    assert regularized_error > ACCEPTED_BACKWARD_ERROR  # the stall that the fallback is for
    x = system.solve(rhs)
    assert system.counts == {"pivoted_factorizations": 1, "pivoted_solves": 1}
    assert system.backward_error(rhs, x) < regularized_error
    reference = sp.linalg.splu(_exact(A)).solve(rhs)  # SciPy's own factorization, unrefined
    assert system.backward_error(rhs, x) <= system.backward_error(rhs, reference)
    # a second solve reuses the pivoted factors
    system.solve(rhs[::-1].copy())
    assert system.counts["pivoted_factorizations"] == 1


def test_well_conditioned_jacobians_make_no_pivoted_factorization():
    m, n = 120, 200
    A = _jacobian(m, n, 4, seed=3)
    projections = Projections()
    null_space, least_squares, row_space = projections(A, m, n, 1e-12, 3, 1e-15)
    rng = np.random.default_rng(4)
    for operator, size in ((null_space, n), (least_squares, n), (row_space, m)):
        operator(rng.standard_normal(size))
    assert projections.counts == {"pivoted_factorizations": 0, "pivoted_solves": 0}
    # the null-space projection is refined to SciPy's orthogonality tolerance (orth_tol = 1e-12 above)
    z = null_space(rng.standard_normal(n))
    norm_a = np.max(np.abs(A).sum(axis=1))
    assert np.max(np.abs(A @ z)) <= 1e-12 * norm_a * np.max(np.abs(z))


def test_an_exactly_singular_system_keeps_the_regularized_solve():
    """Two equal rows of A: a null-space projection (consistent right-hand side) is exact without any
    pivoted factorization; a row-space solve with an inconsistent right-hand side stalls, finds K
    singular and keeps the regularized solve."""
    m, n = 40, 70
    A = _jacobian(m, n, 2, seed=5, dependent=0.0)
    system = QuasiDefiniteAugmentedSystem(A)
    rng = np.random.default_rng(6)
    x = system.solve(np.concatenate([rng.standard_normal(n), np.zeros(m)]))
    assert system.counts["pivoted_factorizations"] == 0
    assert np.linalg.norm(A @ x[:n]) < 1e-13 * np.linalg.norm(x[:n])
    y = system.solve(np.concatenate([np.zeros(n), rng.standard_normal(m)]))
    assert np.all(np.isfinite(y))
    assert system.counts == {"pivoted_factorizations": 1, "pivoted_solves": 0}
