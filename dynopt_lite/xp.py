"""A tiny array namespace shared by the NumPy and the CasADi paths.

Every model equation and every formulation defect in dynopt_lite is written once, in terms of the
functions below, and evaluated either on NumPy arrays (the SciPy path, including complex-step
differentiation, so every function here must accept complex input) or on CasADi ``SX`` symbols (the
CasADi path, which builds the NLP symbolically).

Conventions
-----------
* A *trajectory block* is a 2-D array of shape ``(rows, K)``: one column per time point.
  In NumPy a row ``A[i, :]`` is 1-D of shape ``(K,)``; in CasADi it is ``(1, K)``. Arithmetic between
  rows, and :func:`stack` of rows, behave the same in both.
* Flat vectors are ordered column by column (all rows of point 0, then point 1, ...), which is
  CasADi's native order and NumPy's ``order="F"``. This keeps the Jacobians banded.
* Constant NumPy data combined with symbols must pass through :func:`constant` first.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

_SYMBOLIC = (ca.SX, ca.MX)


def is_symbolic(*values) -> bool:
    """True when any of ``values`` is a CasADi symbol (SX or MX)."""
    return any(isinstance(v, _SYMBOLIC) for v in values)


def _pick(value, numpy_fn, casadi_fn):
    return casadi_fn(value) if isinstance(value, _SYMBOLIC + (ca.DM,)) else numpy_fn(value)


def sin(x):
    """Elementwise sine."""
    return _pick(x, np.sin, ca.sin)


def cos(x):
    """Elementwise cosine."""
    return _pick(x, np.cos, ca.cos)


def constant(values, like):
    """Return NumPy ``values`` in the array type of ``like``.

    A 1-D NumPy array becomes a CasADi row ``(1, K)`` when ``like`` is symbolic, so that it combines
    with symbolic rows; a 2-D array keeps its shape.
    """
    if is_symbolic(values) or not is_symbolic(like):
        return values
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        return ca.DM(values).T
    return ca.DM(values)


def stack(rows, like=None):
    """Stack rows (each ``(K,)`` in NumPy, ``(1, K)`` in CasADi) into a ``(len(rows), K)`` block."""
    if any(is_symbolic(r) for r in rows) or is_symbolic(like):
        return ca.vertcat(*[r if isinstance(r, _SYMBOLIC + (ca.DM,)) else ca.DM(np.atleast_1d(r)).T for r in rows])
    return np.stack([np.broadcast_to(r, np.shape(rows[0]) if np.ndim(rows[0]) else np.shape(r)) for r in rows])


def vstack(blocks):
    """Stack 2-D blocks (same number of columns) on top of each other."""
    if any(is_symbolic(b) for b in blocks):
        return ca.vertcat(*blocks)
    return np.vstack(blocks)


def hstack(blocks):
    """Concatenate 2-D blocks (same number of rows) side by side."""
    if any(is_symbolic(b) for b in blocks):
        return ca.horzcat(*blocks)
    return np.hstack(blocks)


def flatten(block):
    """Flatten a block column by column into a 1-D vector (CasADi: a column)."""
    if is_symbolic(block) or isinstance(block, ca.DM):
        return ca.vec(block)
    return np.ravel(block, order="F")


def _flat_items(vectors):
    """Items of ``vectors`` with nested lists and tuples flattened (their elements are scalars,
    vectors or symbols)."""
    for v in vectors:
        if isinstance(v, (list, tuple)):
            yield from _flat_items(v)
        else:
            yield v


def concat(vectors):
    """Concatenate flat vectors or scalars (NumPy or CasADi columns; nested lists of them are
    flattened) into one flat vector."""
    vectors = list(_flat_items(vectors))
    if any(is_symbolic(v) for v in vectors):
        parts = [v if is_symbolic(v) or isinstance(v, ca.DM) else ca.DM(np.ravel(v)) for v in vectors]
        return ca.vertcat(*[ca.vec(v) for v in parts if v.numel() > 0])
    if len(vectors) == 0:
        return np.zeros(0)
    return np.concatenate([np.ravel(v) for v in vectors])


def vector(values, like):
    """A constant flat vector in the array type of ``like`` (CasADi: a DM column)."""
    if is_symbolic(like):
        return ca.DM(np.ravel(np.asarray(values, dtype=float)))
    return np.asarray(values)


def reshape(vector, rows: int, cols: int):
    """Inverse of :func:`flatten`: a flat vector into a ``(rows, cols)`` block, column by column."""
    if is_symbolic(vector):
        return ca.reshape(vector, rows, cols)
    return np.reshape(vector, (rows, cols), order="F")


def matmul_right(block, matrix):
    """``block @ matrix`` for a block ``(rows, K)`` and a constant (sparse) matrix ``(K, L)``.

    This applies a fixed time stencil (differences, basis functions) to every row at once.
    """
    if is_symbolic(block):
        return ca.mtimes(block, _sparse_dm(matrix))
    return (matrix.T @ block.T).T if hasattr(matrix, "toarray") else block @ matrix


def scale_columns(block, weights):
    """``block`` with column j multiplied by ``weights[j]`` (a constant vector, or a scalar): per-interval
    widths h_k times a block (rows, N) of interval quantities (CasADi has no broadcasting of rows)."""
    weights = np.asarray(weights, dtype=float)
    if weights.ndim == 0:
        return block * float(weights)
    if isinstance(block, _SYMBOLIC + (ca.DM,)):
        import scipy.sparse as sp

        return ca.mtimes(block, _sparse_dm(sp.diags(weights)))
    return block * weights


def _sparse_dm(matrix):
    """A constant matrix as a CasADi DM, keeping SciPy sparsity (a dense DM would make tracing O(N^2))."""
    if not hasattr(matrix, "tocoo"):
        return ca.DM(np.asarray(matrix, dtype=float))
    coo = matrix.tocsr().tocoo()  # duplicates summed
    pattern = ca.Sparsity.triplet(coo.shape[0], coo.shape[1], coo.row.tolist(), coo.col.tolist())
    order = np.lexsort((coo.row, coo.col))  # CasADi stores nonzeros column by column
    return ca.DM(pattern, coo.data[order].astype(float).tolist())


def matvec(matrix, block):
    """``matrix @ block`` for a constant matrix ``(m, rows)`` and a block ``(rows, K)``."""
    if is_symbolic(block):
        return ca.mtimes(ca.DM(np.asarray(matrix)), block)
    return np.asarray(matrix) @ block


def zeros(rows: int, cols: int, like=None):
    """A zero block of the array type of ``like``."""
    if is_symbolic(like):
        return ca.DM.zeros(rows, cols)
    dtype = np.result_type(like) if like is not None else float
    return np.zeros((rows, cols), dtype=dtype)


def solve_points(matrices, rhs):
    """Solve ``M_k x_k = b_k`` at every point k.

    Parameters
    ----------
    matrices : list of list
        ``matrices[i][j]`` is the row (length K) holding entry (i, j) of every ``M_k``.
    rhs : block, shape (n, K)
    """
    n = len(matrices)
    if is_symbolic(rhs) or any(is_symbolic(e) for row in matrices for e in row):
        K = rhs.shape[1]
        cols = []
        for k in range(K):
            Mk = ca.vertcat(*[ca.horzcat(*[_entry(matrices[i][j], k) for j in range(n)]) for i in range(n)])
            cols.append(ca.solve(Mk, rhs[:, k]))
        return ca.horzcat(*cols)
    K = rhs.shape[1]
    M = np.empty((K, n, n), dtype=np.result_type(rhs, *[e for row in matrices for e in row]))
    for i in range(n):
        for j in range(n):
            M[:, i, j] = matrices[i][j]
    return np.linalg.solve(M, rhs.T[:, :, None])[:, :, 0].T


def _entry(row, k):
    if isinstance(row, _SYMBOLIC + (ca.DM,)):
        return row[0, k] if row.shape[0] == 1 else row[k]
    return float(np.broadcast_to(row, (k + 1,))[k]) if np.ndim(row) else float(row)
