"""Sparse derivatives for the SciPy path: a readable NumPy engine and a compiled one.

Two engines give the same sparse Jacobians (to round-off) and Lagrangian Hessians (to the error of
the differences below); tests/formulations/test_derivatives.py checks them against each other and against CasADi:

* ``"compiled"`` (:class:`CompiledSparse`): CasADi functions of the symbols that tracing the
  formulation code once with CasADi SX produced (:class:`dynopt_lite.nlp.NLP`), evaluated numerically
  by CasADi's virtual machine and returned as ``scipy.sparse`` matrices. No model equation is written
  a second time: the symbols are the formulation's own NumPy-style code run on SX. The Hessian is
  CasADi's algorithmic second derivative of the weighted sum of the traced functions, so its cost
  grows with the expression graph (a few small dense blocks per grid point), not with a colouring of
  the whole NLP. The SciPy solve path uses it by default.
* ``"complex-step"`` (:class:`ComplexStepJacobian`, :class:`LagrangianHessian`): everything in
  NumPy, the derivative ideas visible in a few lines:

  - Jacobians by the complex step, exact to round-off (no step-size tuning): for a group of columns
    that share no row (a *colour*), one complex evaluation ``F(z + i eps sum_{j in c} e_j)`` gives all
    their entries, ``Im F / eps``. The number of evaluations is the number of colours: a few times the
    stencil width, not the number of variables.
  - Hessians of the Lagrangian by central differences of those exact gradients, also grouped by
    colours. Dense rows and columns (design variables couple to every node) are recovered by symmetry:
    they are differenced one by one and left out when the remaining columns are coloured. For
    Lagrangians whose third derivatives vanish (linear models, bilinear design coupling) the
    differences carry no truncation error, only round-off amplified by one over the step (taken in SI
    units); otherwise the truncation error is O(step^2).

Sparsity patterns come from tracing the same formulation code once with CasADi symbols.
"""

from __future__ import annotations

import casadi as ca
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
        neighbours = conflicts.indices[conflicts.indptr[j] : conflicts.indptr[j + 1]]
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
            Hd = (self.gradient(z + step * direction, weights) - self.gradient(z - step * direction, weights)) / (
                2 * step
            )
            in_colour = self.colour[cols] == c
            take = in_colour & (col_dense | ~row_dense)
            values[take] = Hd[rows[take]]
            mirror = (self.colour[rows] == c) & row_dense & ~col_dense
            values[mirror] = Hd[cols[mirror]]
        H = sp.csr_matrix((values, (rows, cols)), shape=(self.n, self.n))
        return (H + H.T) / 2


class CompiledSparse:
    """A sparse matrix expression of traced CasADi SX symbols, compiled once into a ``ca.Function``
    and evaluated to ``scipy.sparse.csc_matrix`` with the expression's fixed structure.

    Parameters
    ----------
    name : str
    inputs : list of ca.SX
        The symbols the expression depends on, in the order the call passes their values.
    expression : ca.SX
        Any sparse matrix expression of ``inputs``; its structural nonzeros are the output.
    symmetric : bool
        The expression is symmetric (a Hessian): only its lower triangle is compiled and evaluated, and
        the upper one mirrored from it, so the result is exactly symmetric.
    """

    def __init__(self, name: str, inputs, expression, symmetric: bool = False):
        compiled = ca.tril(expression) if symmetric else expression
        sparsity = compiled.sparsity()
        # the structural nonzeros as one dense column, in CasADi's column-major order
        self.function = ca.Function(name, list(inputs), [compiled.nz[:]])
        self.shape = sparsity.shape
        rows = np.array(sparsity.row(), dtype=np.int64)
        cols = np.repeat(np.arange(self.shape[1]), np.diff(np.array(sparsity.colind(), dtype=np.int64)))
        #: index of the evaluated entry that each stored entry of the result takes
        source = np.arange(rows.size)
        if symmetric:
            mirror = rows != cols
            rows, cols = np.concatenate([rows, cols[mirror]]), np.concatenate([cols, rows[mirror]])
            source = np.concatenate([source, source[mirror]])
        by_column = np.lexsort((rows, cols))
        #: row and column of every stored entry, in CSC order (for scaling the data in place)
        self.rows, self.cols, self._source = rows[by_column], cols[by_column], source[by_column]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.cols, minlength=self.shape[1]))])
        self._identity = not symmetric

    @property
    def nnz(self) -> int:
        return int(self.rows.size)

    def data(self, *values) -> np.ndarray:
        """The structural nonzeros at ``values`` (one array per input), in CSC order."""
        if not self.nnz:
            return np.zeros(0)
        evaluated = np.asarray(self.function(*values), dtype=float).ravel()
        return evaluated if self._identity else evaluated[self._source]

    def matrix(self, data) -> sp.csc_matrix:
        """A CSC matrix of this structure holding ``data`` (e.g. :meth:`data`, rescaled)."""
        return sp.csc_matrix((data, self.rows, self.indptr), shape=self.shape)

    def __call__(self, *values) -> sp.csc_matrix:
        return self.matrix(self.data(*values))
