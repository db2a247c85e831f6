"""Re-solving fast when only numbers change: what a widget does when a slider moves.

A :class:`Resolver` is a :class:`dynopt_lite.session.Session` on the CasADi backend: it traces and
builds the NLP of a problem once per (formulation, grid). Model parameters named in ``parameters``
(e.g. a bump height or a speed) are NLP parameters, and constraint and variable bounds (e.g. a limit)
are numeric data of every call, so a new value costs only a solve (IPOPT, sqpmethod or the library's
SQP), warm-started from the previous optimum with its multipliers.
"""

from __future__ import annotations

from .problem import Problem
from .session import Session


class Resolver(Session):
    """Solve a family of problems that differ only in parameter values and bounds.

    Parameters
    ----------
    problem : Problem
        The first member; later members passed to :meth:`solve` must have the same structure (same
        model, design variables, constraint groups and functions) and may differ in the values of
        ``parameters`` and in bounds.
    formulation : str
        A formulation name (one whose NLP takes parameters: a simultaneous one).
    nodes : int
    parameters : sequence of str
        Model parameters kept symbolic in the NLP.
    solver : str
        A solver of the CasADi backend (:data:`dynopt_lite.solvers.SOLVERS`).
    formulation_options : dict, optional
    **options
        CasADi solver options.
    """

    def __init__(
        self,
        problem: Problem,
        formulation: str = "tr",
        nodes: int = 101,
        parameters=(),
        solver: str = "ipopt",
        formulation_options: dict | None = None,
        **options,
    ):
        super().__init__(
            problem,
            formulation,
            nodes,
            "casadi",
            solver,
            formulation_options=formulation_options,
            parameters=parameters,
            **options,
        )
