"""The result of a comparison: :class:`Comparison` (rows, solutions, reused checkpoint files, the
problem, its limits and the columns' units), the units of a problem's columns and the Jacobian patterns
of the report's figures.

A Comparison is a sequence of its rows (:class:`~dynopt_lite.rows.Row`); ``str()`` gives the aligned
text tables, and in a notebook it renders as an HTML table with the units in its header, the verdicts
marked and no wrapped cells (:func:`dynopt_lite.report.format_html`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .examples import example_of
from .formulations import jacobian_structure
from .problem import Problem
from .report import Sparsity, format_html, format_table
from .rows import Row

__all__ = ["Comparison", "column_units", "sparsity_patterns"]


def column_units(problem: Problem) -> dict:
    """The units of a comparison's columns for ``problem``: ``{"cost": unit, "design": {name: unit},
    "shown": unit of the verification entry the table shows}`` ("" where unknown), from the registered
    example's record and the model's ``parameter_units``."""
    example = example_of(problem)
    parameter_units = getattr(problem.model, "parameter_units", {}) or {}
    return {
        "cost": example.cost_unit if example is not None else "",
        "design": {name: parameter_units.get(name, "") for name in problem.design_names},
        "shown": example.table_unit if example is not None else "",
    }


def sparsity_patterns(problem: Problem, rows: Iterable[Mapping], nodes: int = 11) -> dict[str, Sparsity]:
    """The constraint Jacobian pattern of every formulation in ``rows`` (formulation -> Sparsity), each
    on ``nodes`` grid points (or the row's own grid when coarser) so that its structure stays visible
    in a figure; the rows carry the counts at the solve's grid."""
    grids = {}
    for row in rows:
        grids[row["formulation"]] = max(grids.get(row["formulation"], 0), int(row["nodes"]))
    patterns = {}
    for formulation, largest in grids.items():
        grid = min(nodes, largest)
        pattern, blocks = jacobian_structure(problem, formulation, grid)
        patterns[formulation] = Sparsity(pattern, blocks, grid)
    return patterns


@dataclass(frozen=True, eq=False, repr=False)
class Comparison(Sequence):
    """The result of :func:`dynopt_lite.compare.compare`: a sequence of its rows, in the order formulation-major,
    backend-minor.

    Attributes
    ----------
    rows : tuple of Row
    solutions : tuple of Solution or None
        The Solution of every row (None for a solve that raised, or a reused row stored without one).
    reused : tuple of Path
        The checkpoint file of every row taken from ``checkpoint`` instead of solved.
    problem : Problem
    limits : mapping group -> limit (SI), or None
        The example's group limits (the per-cent column and the verdicts are measured against them).
    units : mapping
        The columns' units (:func:`column_units`), shown in the header of the HTML table.
    """

    rows: tuple[Row, ...]
    solutions: tuple = ()
    reused: tuple[Path, ...] = ()
    problem: Problem | None = None
    limits: Mapping | None = None
    units: Mapping = field(default_factory=dict)

    def __getitem__(self, index):
        return self.rows[index]

    def __len__(self) -> int:
        return len(self.rows)

    def to_json(self) -> list[dict]:
        """The rows as a list of dicts of JSON types (:meth:`Row.to_json`)."""
        return [row.to_json() for row in self.rows]

    def table(self) -> str:
        """The aligned text tables (:func:`dynopt_lite.report.format_table`, with :attr:`limits`)."""
        return format_table(self.rows, self.limits)

    def sparsity(self, nodes: int = 11) -> dict[str, Sparsity]:
        """The Jacobian pattern of every formulation of the rows (:func:`sparsity_patterns`)."""
        return sparsity_patterns(self.problem, self.rows, nodes)

    def _repr_html_(self) -> str:
        return format_html(self.rows, self.limits, self.units)

    def __str__(self) -> str:
        return self.table()

    def __repr__(self) -> str:
        name = getattr(self.problem, "name", None)
        return f"Comparison({name!r}, {len(self.rows)} rows: " + ", ".join(map(repr, self.rows)) + ")"
