"""The report of a comparison: rows of :mod:`dynopt_lite.compare` as text tables, CSV, JSON and figures.

:func:`format_table` prints rows as two aligned tables (the optima with their re-simulation and
``verified`` verdict; the solver effort), :func:`format_html` the same cells as HTML tables for a
notebook (units in the header, verdicts marked, no wrapped cells), :func:`format_diagnostics` the
worst-violated groups of a failed row; :func:`write_csv`, :func:`write_json` and :func:`write_report`
store rows (the report adds the solutions and the figures of :mod:`dynopt_lite.plotting`). Rows are
:class:`~dynopt_lite.rows.Row` objects or the mappings read back from JSON. What a registered example
shows (its verification entry, footnote) comes from its record in :mod:`dynopt_lite.examples.registry`;
this module computes nothing that the harness did not: the figures are drawn from the rows, their
solutions and the Jacobian patterns it is given.
"""

from __future__ import annotations

import csv
import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

from .examples import example_of

#: Footnote of :func:`format_table` for rows of a problem that is not a registered example.
DEFAULT_NOTE = (
    "cost in the problem's units; design in SI; re-sim: the optimum re-simulated with a tight-tolerance integrator"
)


#: The columns of the effort table (the solver's work and the NLP's size).
EFFORT_COLUMNS = (
    "formulation",
    "backend",
    "solver",
    "nodes",
    "success",
    "iterations",
    "time (s)",
    "variables",
    "equality",
    "inequality",
    "jac nnz",
)


def _fmt(value, spec: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def worst_violation(row: Mapping, limits: Mapping | None = None) -> tuple[str, float, float | None] | None:
    """The row's most violated group in the re-simulation: (name, amount SI, amount / limit or None).

    With ``limits`` (group -> limit, SI) groups are ranked by the fraction of their limit."""
    check = row.get("verification") or {}
    violations = {k: v for k, v in (check.get("max_violation") or {}).items() if v}
    if not violations:
        return None

    def fraction(name):
        limit = (limits or {}).get(name)
        return violations[name] / limit if limit else None

    key = (lambda k: fraction(k) if fraction(k) is not None else -1.0) if limits else violations.get
    name = max(violations, key=key)
    return name, violations[name], fraction(name)


def _shown_key(rows: Sequence[Mapping]) -> tuple[str, bool]:
    """(verification entry of the table, whether it is a true peak) for rows of one or more problems."""
    examples = {example_of(row.get("problem")) for row in rows} - {None}
    if len(examples) == 1:
        example = examples.pop()
        return example.shown_key, example.shown_key == example.peak_key
    key = next((k for row in rows for k in (row.get("verification") or {}) if k != "max_violation"), "peak")
    return key, key == "peak" or key.startswith("peak_")


def _design_names(rows: Sequence[Mapping]) -> list[str]:
    names = []
    for row in rows:
        for key in row.get("design") or {}:
            if key not in names:
                names.append(key)
    return names


def _worst_text(row: Mapping, limits: Mapping | None) -> str:
    worst = worst_violation(row, limits)
    if worst is None:
        return "none" if row.get("verification") else "-"
    name, amount, fraction = worst
    return f"{name} {amount:.3g}" + (f" ({100 * fraction:.2f} %)" if fraction is not None else "")


def _tables(rows: Sequence[Mapping], limits: Mapping | None) -> tuple[list[list[str]], list[list[str]]]:
    """The cells of the two tables (optimum, effort), each a header line then one line per row."""
    design_names = _design_names(rows)
    shown, is_peak = _shown_key(rows)
    optimum = [
        ["formulation", "backend", "solver", "nodes", "status", "cost"]
        + design_names
        + ["re-sim peak" if is_peak else f"re-sim {shown}", "worst re-sim violation", "verified"]
    ]
    effort = [list(EFFORT_COLUMNS)]
    for row in rows:
        check = row.get("verification") or {}
        design = row.get("design") or {}
        path = [row["formulation"], row["backend"], row["solver"], str(row["nodes"])]
        optimum.append(
            path
            + [row["status"], _fmt(row.get("cost"), ".5f")]
            + [_fmt(design.get(k), ".6g") for k in design_names]
            + [
                _fmt(check.get(shown), ".5f" if is_peak else ".3g"),
                _worst_text(row, limits),
                _fmt(row.get("verified"), ""),
            ]
        )
        effort.append(
            path
            + [_fmt(row.get("success"), ""), _fmt(row.get("iterations"), "d"), _fmt(row.get("wall_time_s"), ".2f")]
            + [_fmt(row.get(key), "d") for key in ("n_variables", "n_equality", "n_inequality", "jac_nnz")]
        )
    return optimum, effort


def _footnotes(rows: Sequence[Mapping]) -> tuple[str, list[str]]:
    """(the table's note on units, one line per unverified row)."""
    examples = {example_of(row.get("problem")) for row in rows}
    example = examples.pop() if len(examples) == 1 else None
    note = example.table_note if example is not None and example.table_note else DEFAULT_NOTE
    unverified = [
        f"{row['formulation']} on {row['backend']}: {row.get('verification_reason')}"
        for row in rows
        if row.get("verified") is False
    ]
    return note, unverified


def format_table(rows: Sequence[Mapping], limits: Mapping | None = None) -> str:
    """Rows as two aligned tables: the optima (cost, design, re-simulation, verdict) and the solver effort.

    ``limits`` (group -> limit in SI, e.g. :func:`dynopt_lite.examples.suspension.group_limits`)
    adds the worst re-simulated violation in per cent of its limit (default: the limits of a
    :class:`~dynopt_lite.comparison.Comparison` given as ``rows``). The column ``verified`` is the
    row's verdict (:func:`dynopt_lite.rows.judge_verification`; ``-`` when not judged)."""
    limits = getattr(rows, "limits", None) if limits is None else limits
    rows = list(rows)
    optimum, effort = _tables(rows, limits)
    note, unverified = _footnotes(rows)
    return (
        _align(optimum, 5)
        + "\n\n"
        + _align(effort, 4)
        + "\n\n"
        + note
        + "".join("\nnot verified: " + line for line in unverified)
    )


def format_html(rows: Sequence[Mapping], limits: Mapping | None = None, units: Mapping | None = None) -> str:
    """Rows as two HTML tables (the cells of :func:`format_table`), for a notebook.

    The header carries the units (``units``: :func:`dynopt_lite.comparison.column_units`; the cost,
    the design variables and the re-simulated entry, "" where unknown); the verdict cell is marked
    (verified: green check, not verified: red cross on a red ground, not judged: grey dash); a failed
    status is red; no cell of the tables wraps (``white-space: nowrap``; the footnote below them does)."""
    rows = list(rows)
    units = dict(units or {})
    optimum, effort = _tables(rows, limits)
    note, unverified = _footnotes(rows)
    design_units = dict(units.get("design") or {})
    labels = {"cost": units.get("cost", ""), **design_units}
    header = [_with_unit(label, labels.get(label, "")) for label in optimum[0]]
    header[-3] = _with_unit(header[-3], units.get("shown", ""))
    header[-2] = f"{header[-2]} (SI" + (", % of limit)" if limits else ")")
    blocks = [
        _html_table(header, optimum[1:], first_numeric=5, verdict=True, rows=rows),
        _html_table(effort[0], effort[1:], first_numeric=4, verdict=False, rows=rows),
        f"<p><small>{html.escape(note)}</small></p>",
    ]
    blocks += [f"<p style='color:#b00'>not verified: {html.escape(line)}</p>" for line in unverified]
    return "<div>" + "\n".join(blocks) + "</div>"


_CELL = "white-space: nowrap"
_VERDICTS = {
    True: ("&#10003; yes", "color: #070; font-weight: bold"),
    False: ("&#10007; no", "color: #b00; background: #fdd; font-weight: bold"),
    None: ("&ndash;", "color: #888"),
}


def _with_unit(label: str, unit: str) -> str:
    return f"{label} ({unit})" if unit else label


def _html_table(header, lines, first_numeric: int, verdict: bool, rows) -> str:
    def cell(tag, text, index, style=""):
        align = "right" if index >= first_numeric else "left"
        return f"<{tag} style='{_CELL}; text-align: {align}" + (f"; {style}" if style else "") + f"'>{text}</{tag}>"

    head = "".join(cell("th", html.escape(label), i) for i, label in enumerate(header))
    body = []
    for line, row in zip(lines, rows):
        cells = [cell("td", html.escape(text), i) for i, text in enumerate(line)]
        if verdict:
            text, style = _VERDICTS[row.get("verified")]
            cells[-1] = cell("td", text, len(line) - 1, style)
            if not row.get("success"):
                cells[4] = cell("td", html.escape(line[4]), 4, "color: #b00")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table style='{_CELL}'><thead><tr>{head}</tr></thead><tbody>" + "".join(body) + "</tbody></table>"


def format_diagnostics(row: Mapping) -> str:
    """The row's ``diagnostics`` (worst-violated constraint groups at the grid points of a failed
    solve) as an aligned text block, or "" when there are none."""
    entries = row.get("diagnostics") or []
    if not entries:
        return ""
    table = [["group", "violation (SI)", "at t (s)"]]
    table += [[e["group"], _fmt(e.get("violation"), ".3g"), _fmt(e.get("time_s"), ".4g")] for e in entries]
    lines = _align(table, 1).splitlines()
    title = f"{row['formulation']} on {row['backend']}: worst-violated constraint groups at the grid points"
    return "\n".join([title] + ["  " + line for line in lines])


def _align(table: list[list[str]], first_numeric: int) -> str:
    widths = [max(len(str(r[i])) for r in table) for i in range(len(table[0]))]

    def line(cells):
        return "  ".join(
            str(c).rjust(w) if i >= first_numeric else str(c).ljust(w) for i, (c, w) in enumerate(zip(cells, widths))
        ).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(table[0]), rule] + [line(r) for r in table[1:]])


def json_row(row: Mapping) -> dict:
    """A row (a :class:`~dynopt_lite.rows.Row` or a mapping read from JSON) as a dict of JSON types."""
    return row.to_json() if hasattr(row, "to_json") else dict(row)


def flatten_row(row: Mapping) -> dict:
    """A row with nested objects flattened to dotted keys (``design.k1``,
    ``verification.max_violation.seat_travel``): one CSV record. Scalar entries come first, in the
    row's order, then the nested ones; lists become JSON text."""
    row = json_row(row)
    out = {}

    def walk(prefix, value):
        if isinstance(value, Mapping):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        elif isinstance(value, (list, tuple)):
            out[prefix] = json.dumps(value)
        else:
            out[prefix] = value

    nested = [key for key, value in row.items() if isinstance(value, (Mapping, list, tuple))]
    for key, value in row.items():
        if key not in nested:
            out[key] = value
    for key in nested:
        walk(key, row[key])
    return out


def write_csv(rows: Sequence[Mapping], path) -> Path:
    """Write rows as CSV (one record per row, nested fields as dotted columns)."""
    path = Path(path)
    records = [flatten_row(row) for row in rows]
    columns = []
    for record in records:
        for key in record:
            if key not in columns:
                columns.append(key)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        for record in records:
            writer.writerow({k: ("" if v is None else v) for k, v in record.items()})
    return path


def write_json(rows, path) -> Path:
    """Write rows (a list, or one row) as JSON by :func:`dynopt_lite.io.save_table` (bit for bit;
    readable back with :func:`dynopt_lite.io.load_table`)."""
    from .io import save_table

    document = json_row(rows) if isinstance(rows, Mapping) else [json_row(row) for row in rows]
    return save_table(document, path)


def reference_row(rows: Sequence[Mapping]) -> Mapping | None:
    """The successful row with the lowest re-simulated peak (the design the figures show), or None."""
    good = [r for r in rows if r.get("success") and r.get("design")]
    if not good:
        return None

    def peak(row):
        check = row.get("verification") or {}
        value = next((v for k, v in check.items() if k != "max_violation"), None)
        return value if value is not None else math.inf

    return min(good, key=peak)


class Sparsity(NamedTuple):
    """A formulation's constraint Jacobian pattern for a figure: the sparse boolean ``pattern``, its
    labelled ``blocks`` ``(row_groups, column_blocks)`` of (name, start, stop), and the grid ``nodes``
    it was built on (:func:`dynopt_lite.comparison.sparsity_patterns`)."""

    pattern: object
    blocks: tuple
    nodes: int


def write_report(
    rows: Sequence[Mapping],
    directory,
    patterns: Mapping[str, Sparsity] | None = None,
    limits: Mapping | None = None,
    solutions: Sequence | None = None,
) -> list[Path]:
    """Write ``table.csv``, ``table.json``, ``table.txt``, the solutions and the figures to ``directory``.

    ``solutions`` (optional, e.g. a :class:`~dynopt_lite.comparison.Comparison`'s) are stored one
    file each, ``solution_<formulation>_<backend>.npz`` by :func:`dynopt_lite.io.save_solution`, and load
    back bit for bit with :func:`dynopt_lite.io.load_solution`.

    Figures (PNG, matplotlib; call ``matplotlib.use("Agg")`` first where there is no display):
    ``responses.png``, the starting design and the optimum of :func:`reference_row` re-simulated
    (from that row's Solution and its problem; only for problems with design variables), and
    ``sparsity_<formulation>.png`` for every pattern of ``patterns`` (formulation -> :class:`Sparsity`,
    e.g. :func:`dynopt_lite.comparison.sparsity_patterns`, on a grid small enough that the structure
    stays visible; the table has the counts at the solve's grid). Nothing is transcribed here.
    """
    from . import plotting

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    written = [write_csv(rows, directory / "table.csv"), write_json(rows, directory / "table.json")]
    text = directory / "table.txt"
    text.write_text(format_table(rows, limits) + "\n")
    written.append(text)
    solutions = [s for s in (solutions or ()) if s is not None]
    if solutions:
        from .io import save_solution

        for solution in solutions:
            name = f"solution_{solution.formulation}_{solution.backend}.npz"
            written.append(save_solution(solution, directory / name))
    import matplotlib.pyplot as plt

    best = reference_row(rows)
    optimum = next(
        (
            s
            for s in solutions
            if best is not None and (s.formulation, s.backend) == (best["formulation"], best["backend"])
        ),
        None,
    )
    if optimum is not None and optimum.problem.design_names:  # the arm and the gait have no design
        problem = optimum.problem
        designs = {
            "starting design": problem.design_start(),
            f"optimum ({best['formulation']}, {best['backend']}, {best['nodes']} nodes)": [
                best["design"][k] for k in problem.design_names
            ],
        }
        fig = plotting.plot_responses(problem, designs)
        written.append(_save(fig, directory / "responses.png"))
        plt.close(fig)
    for formulation, sparsity in (patterns or {}).items():
        pattern, blocks, nodes = sparsity
        fig = plotting.plot_sparsity(
            pattern, blocks, title=f"{formulation}: constraint Jacobian at {nodes} grid points ({pattern.nnz} nonzeros)"
        )
        written.append(_save(fig, directory / f"sparsity_{formulation}.png"))
        plt.close(fig)
    return written


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path
