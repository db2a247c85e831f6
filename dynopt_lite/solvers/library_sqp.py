"""The library's own sparse SQP (:mod:`dynopt_lite.solvers.sqp`) as a solver of the registry."""

from __future__ import annotations

from .base import Built, RawResult, Solver, WarmStart


class LibrarySQP(Solver):
    """The report's solver class: a sparse line-search SQP over CasADi's compiled derivatives
    (:class:`dynopt_lite.solvers.sqp.SQP`); its options are checked when it is built."""

    name = "sqp"
    backend = "casadi"
    summary = "the library's sparse line-search SQP (the report's solver class)"

    def build(self, nlp) -> LibrarySQPBuilt:
        return LibrarySQPBuilt(self, nlp)


class LibrarySQPBuilt(Built):
    """The SQP's compiled functions of one NLP (:class:`dynopt_lite.solvers.sqp.BuiltSQP`)."""

    def __init__(self, solver: LibrarySQP, nlp):
        from .sqp import BuiltSQP

        super().__init__(solver, nlp)
        options = {**solver.options, "verbose": bool(solver.verbose or solver.options.get("verbose", False))}
        with self.building():
            self.compiled = BuiltSQP(nlp, options)

    def run(self, y0, warm: WarmStart | None = None, nlp=None) -> RawResult:
        multipliers = warm.multipliers if warm is not None else None
        return self.timed(lambda: self.compiled.run(nlp or self.nlp, y0, multipliers))
