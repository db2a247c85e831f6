"""Results that last: save a Solution or a comparison table and load it back unchanged.

A Solution is stored as one ``.npz`` file: its arrays and multipliers (bit for bit) and a JSON header
with the scalars, names, status, stats, violations, iteration history and the multipliers' group
names. The Problem holds Python functions and is not stored;
pass the same problem to :func:`load_solution` to get a Solution whose interpolant and ``verify()``
work again (the formulation's registry entry rebuilds the interpolant, e.g. from the stored decision
vector).
Comparison tables (lists of row dicts of JSON types) are stored as JSON; Python's float repr is the
shortest string that reads back to the same double, so values round-trip bit for bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .results import Solution

_ARRAYS = ("t", "q", "qd", "qdd", "u", "z", "x")
_SCALARS = (
    "formulation",
    "backend",
    "solver",
    "nodes",
    "design",
    "cost",
    "status",
    "message",
    "success",
    "stats",
    "violations",
    "violation_times",
    "formulation_options",
    "history",
)
#: npz key of the i-th multiplier array (its group name is the header's ``multiplier_names[i]``)
_MULTIPLIER_KEY = "multipliers_{}"
FORMAT = "dynopt_lite.solution/1"


def save_solution(solution: Solution, path) -> Path:
    """Write ``solution`` to ``path`` (``.npz`` is appended if missing); returns the path."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    header = {key: getattr(solution, key) for key in _SCALARS}
    header["format"] = FORMAT
    header["problem_name"] = getattr(solution.problem, "name", None)
    arrays = {key: getattr(solution, key) for key in _ARRAYS if getattr(solution, key) is not None}
    header["multiplier_names"] = list(solution.multipliers)
    for i, values in enumerate(solution.multipliers.values()):
        arrays[_MULTIPLIER_KEY.format(i)] = np.asarray(values)
    np.savez(path, header=np.array(json.dumps(header)), **arrays)
    return path


def load_solution(path, problem=None) -> Solution:
    """Read a Solution written by :func:`save_solution`.

    Parameters
    ----------
    path : str or Path
    problem : Problem, optional
        The problem that was solved; needed for the interpolant and ``verify()``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"solution file {path} not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            arrays = {key: data[key] for key in _ARRAYS if key in data.files}
            multipliers = {
                name: data[_MULTIPLIER_KEY.format(i)] for i, name in enumerate(header.get("multiplier_names", []))
            }
    except (ValueError, KeyError, OSError) as err:
        raise ValueError(f"{path} is not a dynopt_lite solution file: {err}") from None
    if header.get("format") != FORMAT:
        raise ValueError(f"{path} is not a dynopt_lite solution file (format {header.get('format')!r})")
    fields = {key: header[key] for key in _SCALARS if key in header}
    fields["multipliers"] = multipliers
    fields["problem"] = problem
    for key in _ARRAYS:
        fields[key] = arrays.get(key)
    solution = Solution(**fields)
    from .formulations import formulation_entry

    solution.interpolant = formulation_entry(solution.formulation).stored_interpolant(solution, problem)
    return solution


def save_table(rows: list[dict], path) -> Path:
    """Write a comparison table (list of JSON-compatible row dicts) as JSON."""
    path = Path(path)
    path.write_text(json.dumps(rows, indent=1, allow_nan=False))
    return path


def load_table(path) -> list[dict]:
    """Read a comparison table written by :func:`save_table`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"table file {path} not found")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON: {err.msg} at line {err.lineno}") from None
