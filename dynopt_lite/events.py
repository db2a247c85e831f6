"""Progress of a comparison as event objects: what :func:`dynopt_lite.compare.compare` tells its
``progress`` callback before and after every solve.

    SolveStarted    item ``index`` of ``total`` begins (problem, formulation, backend, solver, grid)
    SolveFinished   it ended with ``row`` after ``seconds`` of set-up, solve and re-simulation
    RowReused       its finished row was taken from a checkpoint (``path``) instead of solved

Every event carries ``index`` and ``total`` (1-based item of the comparison), ``done`` (how many items
are finished once it happened) and ``text`` (one line without the ``[index/total]`` prefix);
``str(event)`` is the line the command line prints, ``[index/total] text``. A progress bar reads
``done``, ``total`` and ``text``; a callback that only prints (``progress=print``) shows the lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .rows import Row

__all__ = ["Event", "SolveStarted", "SolveFinished", "RowReused"]


@dataclass(frozen=True)
class Event:
    """Something that happened to item ``index`` (1-based) of a comparison of ``total`` solves."""

    index: int
    total: int

    @property
    def done(self) -> int:
        """The number of finished items once this event happened."""
        return self.index

    @property
    def text(self) -> str:
        """The event in words, one line."""
        raise NotImplementedError

    def __str__(self) -> str:
        return f"[{self.index}/{self.total}] {self.text}"


@dataclass(frozen=True)
class SolveStarted(Event):
    """A solve begins: ``formulation`` on ``backend`` with ``solver`` at ``nodes`` grid points."""

    problem: str
    formulation: str
    backend: str
    solver: str
    nodes: int

    @property
    def done(self) -> int:
        return self.index - 1

    @property
    def text(self) -> str:
        return f"{self.problem}: {self.formulation} on {self.backend} ({self.solver}), {self.nodes} nodes ..."


@dataclass(frozen=True)
class SolveFinished(Event):
    """A solve ended with ``row``; ``seconds`` (s) include the set-up and the re-simulation."""

    row: Row
    seconds: float

    @property
    def text(self) -> str:
        row = self.row
        return (
            f"{row.formulation} on {row.backend}: {row.status}"
            + (f", cost {row.cost:.6g}" if row.cost is not None else "")
            + (", not verified" if row.verified is False else "")
            + f" ({self.seconds:.1f} s with set-up and re-simulation)"
        )


@dataclass(frozen=True)
class RowReused(Event):
    """The finished ``row`` stored at ``path`` (a checkpoint file) was taken instead of a solve."""

    row: Row
    path: Path

    @property
    def text(self) -> str:
        return (
            f"{self.row.formulation} on {self.row.backend}: {self.row.status}, reused the finished row {self.path.name}"
        )
