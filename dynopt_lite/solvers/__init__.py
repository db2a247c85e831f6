"""Solver paths: SciPy (trust-constr, SLSQP) and CasADi (IPOPT, sqpmethod)."""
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


class EvaluationError(RuntimeError):
    """An NLP function could not be evaluated at a point the solver asked for (e.g. a simulation
    inside it did not converge). :func:`dynopt_lite.api.solve` turns it into a failed solve whose
    status is the subclass's ``status``."""

    status = "evaluation_failed"
