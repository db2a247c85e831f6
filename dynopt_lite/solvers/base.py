"""The solver protocol: a :class:`Solver` builds over an NLP once (:meth:`Solver.build`), and the
:class:`Built` it returns runs from any scaled starting point (:meth:`Built.run`) as often as asked,
returning a :class:`RawResult`.

    solver = solver_class("ipopt")(options, verbose=False)     # dynopt_lite.solvers.registry
    built = solver.build(nlp)                                  # compile once
    raw = built.run(y0, warm=None)                             # solve, many times

``warm`` is None (a cold start) or a :class:`WarmStart`: a primal start from an earlier optimum
(``multipliers`` None) or a primal-dual one with that optimum's multipliers. Each solver says what a
warm start changes in its options (:attr:`Solver.warm_start_options`,
:attr:`Solver.dual_warm_start_options`). ``run`` may take a rebound NLP of the same structure
(``nlp=``, :meth:`dynopt_lite.nlp.NLP.rebind`): other bounds and parameter values, the same build.

Every RawResult carries ``timings``: seconds of wall and process time of building the solver's own
objects (``build_s``, ``build_cpu_s``, zero when an earlier run built them) and of the run
(``run_s``, ``run_cpu_s``), plus the solver's own time entries where it reports them.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np


@dataclass
class RawResult:
    """What a solver returns: scaled solution y and the solver's own verdict.

    ``multipliers``: (lam_y, lam_g) of the scaled NLP, in CasADi's convention: the gradient of
    f + lam_g . g + lam_y . y vanishes, so a multiplier is positive at an active upper bound, negative
    at an active lower bound and zero where its constraint is slack (None when the solver gives none).
    ``history``: one dict per iteration, entry 0 the starting point (keys ``iteration``, ``objective``
    of the scaled NLP, ``primal_infeasibility``, ``dual_infeasibility`` and the solver's own, such as
    ``barrier_parameter``, ``step_length``, ``trust_radius``); None when not recorded.
    ``timings``: name -> seconds (see the module docstring). ``stats``: the solver's own scalar
    statistics (CasADi's ``stats()`` entries, the SciPy path's evaluation counts), name -> number or text.
    """

    y: np.ndarray
    success: bool
    status: str
    message: str
    iterations: int
    multipliers: tuple | None = None
    history: list | None = None
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)


class EvaluationError(RuntimeError):
    """An NLP function could not be evaluated at a point the solver asked for (e.g. a simulation
    inside it did not converge). A session turns it into a failed solve whose status is the
    subclass's ``status``."""

    status = "evaluation_failed"


@dataclass(frozen=True)
class WarmStart:
    """A warm start from an earlier optimum: its point is the starting point given to
    :meth:`Built.run`; ``multipliers`` (lam_y, lam_g) of the same NLP, CasADi's convention, or None
    (a primal warm start)."""

    multipliers: tuple | None = None


class Solver:
    """One solver of the registry (:mod:`dynopt_lite.solvers.registry`).

    Class attributes: ``name`` and ``backend`` (the ``solver=`` and ``backend=`` of
    :func:`dynopt_lite.solve`); ``kind``, "optimizer" or "square" (Newton's method on a square
    system, :func:`dynopt_lite.simulate_formulation`); ``summary`` (one line for ``help(dl.solve)``);
    ``defaults``, the library's option defaults that the answer depends on, under the caller's
    options and recorded by the harness; ``warm_start_options`` and ``dual_warm_start_options``, the
    options a primal or a primal-dual warm start adds (under, respectively over, the caller's);
    ``free_horizon_defaults``, options a problem with a free horizon adds under the caller's (and the
    formulation's) options.

    Parameters
    ----------
    options : dict, optional
        The caller's options, merged over ``defaults``.
    verbose : bool
        Print the solver's own output.
    """

    name: ClassVar[str] = ""
    backend: ClassVar[str] = ""
    kind: ClassVar[str] = "optimizer"
    summary: ClassVar[str] = ""
    defaults: ClassVar[dict] = {}
    free_horizon_defaults: ClassVar[dict] = {}
    warm_start_options: ClassVar[dict] = {}
    dual_warm_start_options: ClassVar[dict] = {}

    def __init__(self, options: dict | None = None, verbose: bool = False):
        self.check_options(dict(options or {}))
        self.given = dict(options or {})
        self.options = {**self.defaults, **self.given}
        self.verbose = bool(verbose)

    @classmethod
    def check_options(cls, options: dict) -> None:
        """Raise a ValueError naming an option the solver does not take (default: no check here;
        the solver itself rejects unknown names when it is built)."""

    def build(self, nlp) -> Built:
        """The solver's objects over ``nlp`` (a :class:`dynopt_lite.nlp.NLP` or the conventional
        formulation's NLP-like object)."""
        raise NotImplementedError


class Built:
    """A solver built over one NLP; :meth:`run` solves it (or a rebinding of it) from ``y0``."""

    def __init__(self, solver: Solver, nlp):
        self.solver, self.nlp = solver, nlp
        self._build_s = self._build_cpu_s = 0.0

    def run(self, y0, warm: WarmStart | None = None, nlp=None) -> RawResult:
        """Solve from the scaled point ``y0``; ``nlp`` (default: the built one) may be a rebinding."""
        raise NotImplementedError

    @contextmanager
    def building(self):
        """Time a build step (added to the next run's ``build_s``)."""
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self._build_s += time.perf_counter() - wall
            self._build_cpu_s += time.process_time() - cpu

    def timed(self, solve) -> RawResult:
        """``solve()`` (returning a RawResult) with the run's and the pending build's timings added."""
        wall, cpu = time.perf_counter(), time.process_time()
        built_wall, built_cpu = self._build_s, self._build_cpu_s
        raw = solve()
        timings = {
            "build_s": self._build_s,
            "build_cpu_s": self._build_cpu_s,
            "run_s": time.perf_counter() - wall - (self._build_s - built_wall),
            "run_cpu_s": time.process_time() - cpu - (self._build_cpu_s - built_cpu),
        }
        self._build_s = self._build_cpu_s = 0.0
        raw.timings = {**timings, **raw.timings}
        return raw
