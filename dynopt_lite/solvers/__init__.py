"""Solver paths: SciPy (trust-constr, SLSQP) and CasADi (IPOPT, sqpmethod with qrqp, and ``"sqp"``).

``"sqp"`` is the report's solver class, a sparse SQP method like SNOPT: the library's own line-search
SQP of :mod:`dynopt_lite.solvers.sqp` (exact sparse Lagrangian Hessian from CasADi, regularized by an
inertia check of the KKT matrix, QPs by PIQP, l1 merit function), on the CasADi backend.
"""
from dataclasses import dataclass

import numpy as np

SOLVERS = {"scipy": ("trust-constr", "slsqp"), "casadi": ("ipopt", "sqpmethod", "sqp")}
DEFAULT_SOLVER = {"scipy": "trust-constr", "casadi": "ipopt"}


@dataclass
class RawResult:
    """What a backend returns: scaled solution y and the solver's own verdict."""

    y: np.ndarray
    success: bool
    status: str
    message: str
    iterations: int
    multipliers: tuple | None = None
    #: per-iteration records of the solver (a list of dicts; the SQP of :mod:`.sqp` fills it)
    history: list | None = None
