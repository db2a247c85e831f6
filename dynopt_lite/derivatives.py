"""Sparse derivatives for the SciPy path, in plain NumPy.

* Jacobians by the complex step, exact to round-off (no step-size tuning): for a group of columns
  that share no row (a *colour*), one complex evaluation ``F(z + i eps sum_{j in c} e_j)`` gives all
  their entries, ``Im F / eps``. The number of evaluations is the number of colours: a few times the
  stencil width, not the number of variables.
* Hessians of the Lagrangian by central differences of those exact gradients, also grouped by colours.
  Dense rows and columns (design variables couple to every node) are recovered by symmetry: they are
  differenced one by one and left out when the remaining columns are coloured. For Lagrangians whose
  third derivatives vanish (linear models, bilinear design coupling) the result is exact to
  round-off; otherwise its error is O(eps^2) ~ 1e-12 relative.

Sparsity patterns come from tracing the same formulation code once with CasADi symbols.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

COMPLEX_STEP = 1e-30
HESSIAN_STEP = 1e-6


def greedy_colouring(pattern: sp.spmatrix, ignore_rows=None) -> np.ndarray:
    """Colour the columns of ``pattern`` so that no two columns of a colour share a row.

    Parameters
    ----------
    pattern : sparse matrix (m, n)
    ignore_rows : array of int, optional
        Rows whose conflicts are ignored (recovered otherwise).
    """
    P = sp.csr_matrix(pattern, dtype=bool).astype(np.int8)
    if ignore_rows is not None and len(ignore_rows):
        keep = np.ones(P.shape[0], dtype=bool)
        keep[ignore_rows] = False
        P = P[keep]
    conflicts = (P.T @ P).tocsr()
    n = P.shape[1]
    colour = np.full(n, -1, dtype=int)
    for j in range(n):
        neighbours = conflicts.indices[conflicts.indptr[j]:conflicts.indptr[j + 1]]
        used = set(colour[neighbours][colour[neighbours] >= 0].tolist())
        c = 0
        while c in used:
            c += 1
        colour[j] = c
    return colour


class ComplexStepJacobian:
    """Exact sparse Jacobian of a vector function by coloured complex steps.

    Parameters
    ----------
    fun : callable z -> 1-D array (must accept complex z)
    pattern : sparse (m, n) structural pattern of dF/dz
    """

    def __init__(self, fun, pattern: sp.spmatrix):
        self.fun = fun
        self.pattern = sp.csc_matrix(pattern, dtype=bool)
        self.shape = self.pattern.shape
        self.colour = greedy_colouring(self.pattern)
        self.n_colours = int(self.colour.max()) + 1 if self.shape[1] else 0
        coo = self.pattern.tocoo()
        self._rows, self._cols = coo.row, coo.col

    def __call__(self, z) -> sp.csr_matrix:
        z = np.asarray(z, dtype=float)
        values = np.empty(self._rows.size)
        for c in range(self.n_colours):
            direction = (self.colour == c).astype(float)
            dF = np.imag(self.fun(z + 1j * COMPLEX_STEP * direction)) / COMPLEX_STEP
            mask = self.colour[self._cols] == c
            values[mask] = dF[self._rows[mask]]
        return sp.csr_matrix((values, (self._rows, self._cols)), shape=self.shape)


class LagrangianHessian:
    """Sparse Hessian of L(z) = w^T F(z) by coloured central differences of exact gradients.

    Parameters
    ----------
    jacobian : ComplexStepJacobian of F
    pattern : sparse (n, n) symmetric structural pattern of the Hessian
    """

    def __init__(self, jacobian: ComplexStepJacobian, pattern: sp.spmatrix):
        self.jacobian = jacobian
        P = sp.csc_matrix(pattern, dtype=bool)
        P = (P + P.T).tocsc()
        n = P.shape[0]
        nnz_per_col = np.diff(P.indptr)
        # dense: the design-variable and peak columns, far fuller than an ordinary state column
        # (whose count grows with the number of DOF)
        typical = float(np.median(nnz_per_col[nnz_per_col > 0])) if np.any(nnz_per_col) else 0.0
        threshold = max(20, n // 10, int(4 * typical))
        self.dense = np.flatnonzero(nnz_per_col > threshold)
        is_dense = np.zeros(n, dtype=bool)
        is_dense[self.dense] = True
        sparse_cols = np.flatnonzero(~is_dense)
        colour = np.full(n, -1)
        if sparse_cols.size:
            sub = greedy_colouring(P[:, sparse_cols], ignore_rows=self.dense)
            colour[sparse_cols] = sub
        n_sparse_colours = int(colour.max()) + 1 if sparse_cols.size else 0
        for k, j in enumerate(self.dense):
            colour[j] = n_sparse_colours + k
        self.colour, self.is_dense, self.n = colour, is_dense, n
        self.n_colours = n_sparse_colours + len(self.dense)
        coo = P.tocoo()
        self._rows, self._cols = coo.row, coo.col
        self.pattern = P

    def gradient(self, z, weights) -> np.ndarray:
        return self.jacobian(z).T @ weights

    def __call__(self, z, weights) -> sp.csr_matrix:
        if self._rows.size == 0:
            return sp.csr_matrix((self.n, self.n))
        z = np.asarray(z, dtype=float)
        rows, cols = self._rows, self._cols
        values = np.zeros(rows.size)
        # entries (i, j) with j a sparse column and i not dense: from j's colour
        # entries in dense columns: from their own difference; (dense row, sparse col): by symmetry
        col_dense, row_dense = self.is_dense[cols], self.is_dense[rows]
        for c in range(self.n_colours):
            direction = (self.colour == c).astype(float)
            step = HESSIAN_STEP
            Hd = (self.gradient(z + step * direction, weights)
                  - self.gradient(z - step * direction, weights)) / (2 * step)
            in_colour = self.colour[cols] == c
            take = in_colour & (col_dense | ~row_dense)
            values[take] = Hd[rows[take]]
            mirror = (self.colour[rows] == c) & row_dense & ~col_dense
            values[mirror] = Hd[cols[mirror]]
        H = sp.csr_matrix((values, (rows, cols)), shape=(self.n, self.n))
        return (H + H.T) / 2
