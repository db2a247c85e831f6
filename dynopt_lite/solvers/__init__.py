"""Solver paths: SciPy (trust-constr, SLSQP) and CasADi (IPOPT, sqpmethod with qrqp, and ``"sqp"``).

``"sqp"`` is the report's solver class, a sparse SQP method like SNOPT: the library's own line-search
SQP of :mod:`dynopt_lite.solvers.sqp` (exact sparse Lagrangian Hessian from CasADi, regularized by an
inertia check of the KKT matrix, QPs by a working-set KKT step or PIQP, l1 merit function), on the
CasADi backend.
"""

from dataclasses import dataclass

import numpy as np

SOLVERS = {"scipy": ("trust-constr", "slsqp"), "casadi": ("ipopt", "sqpmethod", "sqp")}
DEFAULT_SOLVER = {"scipy": "trust-constr", "casadi": "ipopt"}


@dataclass
class RawResult:
    """What a backend returns: scaled solution y and the solver's own verdict.

    ``multipliers``: (lam_y, lam_g) of the scaled NLP, in CasADi's convention: the gradient of
    f + lam_g . g + lam_y . y vanishes, so a multiplier is positive at an active upper bound, negative
    at an active lower bound and zero where its constraint is slack (None when the solver gives none).
    ``history``: one dict per iteration, entry 0 the starting point (keys ``iteration``, ``objective``
    of the scaled NLP, ``primal_infeasibility``, ``dual_infeasibility`` and the solver's own, such as
    ``barrier_parameter``, ``step_length``, ``trust_radius``); None when not recorded.
    """

    y: np.ndarray
    success: bool
    status: str
    message: str
    iterations: int
    multipliers: tuple | None = None
    history: list | None = None


class EvaluationError(RuntimeError):
    """An NLP function could not be evaluated at a point the solver asked for (e.g. a simulation
    inside it did not converge). :func:`dynopt_lite.api.solve` turns it into a failed solve whose
    status is the subclass's ``status``."""

    status = "evaluation_failed"
