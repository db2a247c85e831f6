"""The BLAS threads a solve runs with.

The NLPs of this package are sparse and small per block: IPOPT's sparse factorization (MUMPS, in
CasADi's build) and SLSQP's dense matrices of a few hundred rows call BLAS on small blocks, where
OpenBLAS's worker threads cost more than they give, and far more once the threads outnumber the free
cores (``pytest -n 2``, a parameter sweep on two workers, a busy laptop). So CasADi's solvers run
with one BLAS thread (:func:`pin_casadi_blas`) and SLSQP by default too (:func:`blas_threads`, the
SciPy path's option ``blas_threads``); benchmarks/README.md measures the effect.
The numbers do not depend on the count: the same solve gives the same optimum with 1, 2 or 4 threads.

Two kinds of BLAS are in the process: NumPy's and SciPy's OpenBLAS (limited through threadpoolctl),
and the OpenBLAS that CasADi's IPOPT plugin links (``libcasadi-tp-openblas``, which threadpoolctl
does not recognise; set through its own ``openblas_set_num_threads``).
"""

from __future__ import annotations

import ctypes
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from threadpoolctl import threadpool_limits


@lru_cache(maxsize=1)
def _casadi_openblas():
    """CasADi's bundled OpenBLAS (the library its IPOPT plugin uses), or None when this CasADi build
    has none."""
    try:
        import casadi
    except ImportError:  # pragma: no cover - casadi is a dependency
        return None
    for path in sorted(Path(casadi.__file__).parent.glob("libcasadi-tp-openblas.so*")):
        try:
            library = ctypes.CDLL(str(path))
            library.openblas_get_num_threads.restype = ctypes.c_int
            library.openblas_set_num_threads.argtypes = [ctypes.c_int]
            return library
        except (OSError, AttributeError):
            continue
    return None


#: BLAS threads of CasADi's own OpenBLAS for the whole process. It is set once, when the CasADi
#: backend is imported, before any CasADi solve starts OpenBLAS's thread pool (lowering the count of
#: a pool that already runs does not stop its threads from spinning).
CASADI_BLAS_THREADS = 1


def pin_casadi_blas(threads: int = CASADI_BLAS_THREADS) -> bool:
    """Set the threads of CasADi's bundled OpenBLAS; False when this CasADi build has none."""
    library = _casadi_openblas()
    if library is None:
        return False
    library.openblas_set_num_threads(int(threads))
    return True


@contextmanager
def blas_threads(threads: int | None):
    """Run the block with at most ``threads`` threads in NumPy's and SciPy's BLAS (None: leave them
    as they are), restoring the previous counts afterwards."""
    if threads is None:
        yield
        return
    with threadpool_limits(int(threads), user_api="blas"):
        yield
