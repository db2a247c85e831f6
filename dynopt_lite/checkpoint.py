"""The finished rows of a comparison kept in a folder, so that an interrupted comparison resumes.

Each finished row is one file ``row_<formulation>_<backend>_<digest>.json`` holding ``{"key": ...,
"row": ...}`` (the key is what the row depends on, :func:`dynopt_lite.compare.row_key`; the row is
:meth:`dynopt_lite.rows.Row.to_json`) and, next to it, the ``.npz`` of its Solution
(:func:`dynopt_lite.io.save_solution`). Every file is written atomically (a temporary file renamed
into place), the solution before the row, so a row file present marks a finished row. The digest is a
hash of the key: rows of other arguments never match.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

from .rows import Row

#: Format tag of the stored rows of a checkpoint directory (part of every key).
ROW_FORMAT = "dynopt_lite.row/1"

__all__ = ["ROW_FORMAT", "Checkpoint", "write_atomically"]


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write(temporary path)`` in ``path``'s folder, then rename it to ``path`` (all or nothing)."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".partial-", suffix=path.suffix)
    os.close(handle)
    try:
        write(Path(temporary))
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class Checkpoint:
    """The finished rows of a comparison in ``directory`` (created if missing)."""

    def __init__(self, directory):
        self.directory = Path(directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ValueError(f"checkpoint: cannot create the folder {self.directory}: {err.strerror or err}") from None

    def path(self, key: Mapping) -> Path:
        """The row file of ``key``."""
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        return self.directory / f"row_{key['formulation']}_{key['backend']}_{digest}.json"

    def load(self, key: Mapping, problem) -> tuple[Row, object] | None:
        """``(row, solution or None)`` stored under ``key``, or None (never stored, unreadable, or a
        failed solve that raised, which is tried again)."""
        from .io import load_solution

        path = self.path(key)
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(stored, dict) or stored.get("key") != key or stored.get("row", {}).get("status") == "error":
            return None
        try:
            row = Row.from_json(stored["row"])
        except (KeyError, TypeError, ValueError):
            return None
        npz = path.with_suffix(".npz")
        try:
            solution = load_solution(npz, problem) if npz.is_file() else None
        except (OSError, ValueError):
            return None  # an unreadable solution file: solve the row again
        return row, solution

    def save(self, key: Mapping, row: Row, solution) -> Path:
        """Store a finished row (and its Solution) atomically: the solution first, then the row file,
        whose presence marks the row finished."""
        from .io import save_solution

        path = self.path(key)
        if solution is not None:
            write_atomically(path.with_suffix(".npz"), lambda temporary: save_solution(solution, temporary))
        text = json.dumps({"key": key, "row": row.to_json()}, indent=1, allow_nan=False)
        write_atomically(path, lambda temporary: temporary.write_text(text))
        return path
