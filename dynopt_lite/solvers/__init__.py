"""Solvers: one protocol (:mod:`~dynopt_lite.solvers.base`: ``Solver.build(nlp) -> Built``,
``Built.run(y0, warm) -> RawResult`` with multipliers, history and timings), one class per solver and
one registry of names (:mod:`~dynopt_lite.solvers.registry`).

CasADi backend: IPOPT and sqpmethod (:mod:`~dynopt_lite.solvers.casadi_backend`) and ``"sqp"``, the
report's solver class, a sparse SQP method like SNOPT: the library's own line-search SQP of
:mod:`dynopt_lite.solvers.sqp` (exact sparse Lagrangian Hessian from CasADi, regularized by an inertia
check of the KKT matrix, QPs by a working-set KKT step or PIQP, l1 merit function). SciPy backend:
trust-constr and SLSQP (:mod:`~dynopt_lite.solvers.scipy_backend`). Square systems: Newton's method
(:mod:`~dynopt_lite.solvers.newton`).
"""

from .base import Built, EvaluationError, RawResult, Solver, WarmStart
from .registry import BACKEND_OF, DEFAULT_SOLVER, REGISTRY, SOLVER_OPTIONS, SOLVERS, solver_class, solver_table

__all__ = [
    "BACKEND_OF",
    "Built",
    "DEFAULT_SOLVER",
    "EvaluationError",
    "REGISTRY",
    "RawResult",
    "SOLVERS",
    "SOLVER_OPTIONS",
    "Solver",
    "WarmStart",
    "solver_class",
    "solver_table",
]
