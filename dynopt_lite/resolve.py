"""Re-solving fast when only numbers change: what a widget does when a slider moves.

A :class:`Resolver` traces and builds the CasADi NLP of a problem once per (formulation, grid).
Model parameters named in ``parameters`` (e.g. a bump height or a speed) are NLP parameters, and
constraint and variable bounds (e.g. a limit) are numeric data of every call, so a new value costs only
a solve (IPOPT, sqpmethod or the library's SQP), warm-started from the previous optimum with its
multipliers.
"""

from __future__ import annotations

import time

import numpy as np

from .api import WARM_START_MU_INIT, _solution, _trajectory_source
from .formulations import get_formulation
from .nlp import NLP
from .problem import Problem
from .solvers import casadi_backend
from .validation import check_choice


class Resolver:
    """Solve a family of problems that differ only in parameter values and bounds.

    Parameters
    ----------
    problem : Problem
        The first member; later members passed to :meth:`solve` must have the same structure (same
        model, design variables, constraint groups and functions) and may differ in the values of
        ``parameters`` and in bounds.
    formulation : str
        A simultaneous formulation name.
    nodes : int
    parameters : sequence of str
        Model parameters kept symbolic in the NLP.
    solver : {"ipopt", "sqpmethod", "sqp"}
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
        check_choice("solver", solver, ("ipopt", "sqpmethod", "sqp"))
        start = time.perf_counter()
        self.formulation, self.nodes, self.solver = formulation, nodes, solver
        self.formulation_options = dict(formulation_options or {})
        transcription = get_formulation(formulation)(problem, nodes, **self.formulation_options)
        source, design = _trajectory_source(problem, "simulation")
        self.nlp = NLP(transcription, transcription.initial_guess(source, design), parameters=parameters)
        self.options = dict(options)
        self._nlpsol = casadi_backend.build(self.nlp, solver, self.options)
        self.build_time = time.perf_counter() - start
        self.last = None
        self._multipliers = None

    def solve(self, problem: Problem | None = None, initial_guess=None):
        """Solve ``problem`` (default: the first one) reusing the built NLP; warm-started from the
        previous solve (or ``initial_guess``, a Solution or "simulation")."""
        start = time.perf_counter()
        if problem is None:
            nlp = self.nlp
        else:
            transcription = get_formulation(self.formulation)(problem, self.nodes, **self.formulation_options)
            nlp = self.nlp.rebind(transcription)
        transcription = nlp.transcription
        multipliers = None
        if initial_guess is None and self.last is not None:
            z0, multipliers = self.last.z, self._multipliers
        elif initial_guess is None:
            z0 = nlp.z0
        else:
            source, design = _trajectory_source(transcription.problem, initial_guess)
            z0 = transcription.initial_guess(source, design)
        y0 = nlp.to_scaled(np.clip(z0, nlp.lbz, nlp.ubz))
        build_time = time.perf_counter() - start
        nlpsol = self._nlpsol
        if multipliers is not None and self.solver == "ipopt" and "ipopt.warm_start_init_point" not in self.options:
            nlpsol = self._warm_nlpsol()
        start = time.perf_counter()
        raw = casadi_backend.run(nlpsol, nlp, y0, multipliers)
        solution = _solution(
            transcription.problem,
            transcription,
            nlp,
            raw,
            "casadi",
            self.solver,
            build_time,
            time.perf_counter() - start,
            self.formulation_options,
        )
        if solution.success:
            self.last, self._multipliers = solution, raw.multipliers
        return solution

    def _warm_nlpsol(self):
        if not hasattr(self, "_warm"):
            options = dict(self.options)
            options.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.mu_init": WARM_START_MU_INIT,
                    "ipopt.warm_start_bound_push": 1e-6,
                    "ipopt.warm_start_mult_bound_push": 1e-6,
                }
            )
            self._warm = casadi_backend.build(self.nlp, self.solver, options)
        return self._warm
