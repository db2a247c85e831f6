"""Solver paths: SciPy (trust-constr, SLSQP) and CasADi (IPOPT, sqpmethod with qrqp)."""
from dataclasses import dataclass

import numpy as np

SOLVERS = {"scipy": ("trust-constr", "slsqp"), "casadi": ("ipopt", "sqpmethod")}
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
