"""dynopt_lite: optimization-based formulations for simulation and design of dynamic systems.

A teaching library after Wang & Arora, "Optimization-Based Formulations for Simulation and Design of
Dynamic Digital Human Models": the conventional (nested) formulation with design sensitivity analysis,
TR and HS collocation of the first-order equations, and CD, Newmark, Hermite and Spline directly on the
second-order equations, solved by SciPy or CasADi.
"""

from .api import simulate_formulation, solve, transcribe
from .formulations import FORMULATIONS
from .formulations.conventional import design_gradients, newmark_response
from .models.activation import ForceActivation
from .problem import (
    BoundaryCondition,
    Cost,
    DesignConstraint,
    DesignVariable,
    FreeHorizon,
    PathConstraint,
    Problem,
    Response,
)
from .refine import refine
from .results import Solution, Verification, check_design
from .simulation import simulate
from .solvers import SOLVERS

__version__ = "0.1.0"


def __getattr__(name: str):
    """``dl.sweep``: the parameter studies (:mod:`dynopt_lite.studies`), imported when first used."""
    if name == "sweep":
        from .studies import sweep

        return sweep
    raise AttributeError(f"module 'dynopt_lite' has no attribute {name!r}")


__all__ = [
    "refine",
    "solve",
    "simulate_formulation",
    "simulate",
    "transcribe",
    "check_design",
    "newmark_response",
    "design_gradients",
    "Problem",
    "FreeHorizon",
    "DesignVariable",
    "PathConstraint",
    "DesignConstraint",
    "BoundaryCondition",
    "Cost",
    "Response",
    "Solution",
    "Verification",
    "ForceActivation",
    "FORMULATIONS",
    "SOLVERS",
    "sweep",
]
