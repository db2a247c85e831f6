"""Reading the project's data files (``data/*.json``: model parameters and benchmark definitions).

Each file holds SI values with units and provenance. The files live in the repository's top-level
``data/`` folder and are shipped inside the wheel as the package data of ``dynopt_lite.data``.
:func:`data_directory` finds them: the ``data/`` folder of the source checkout the package is imported
from (an editable install, or the checkout on ``PYTHONPATH``), so code and data always come from the
same tree, else the installed package data, read through :mod:`importlib.resources`. Values are read
with :func:`load_data`, which reports a missing or malformed file, or a missing field, in one readable
sentence.
"""

from __future__ import annotations

import json
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from .validation import MissingFieldError

DATA_PACKAGE = "dynopt_lite.data"


def data_directory() -> Traversable:
    """The folder holding the data files.

    ``<checkout>/data`` when the package is imported from a source checkout (the folder beside
    ``dynopt_lite/`` that also holds ``pyproject.toml``); otherwise the resources of the installed
    package ``dynopt_lite.data``. The checkout comes first so that a checkout put on ``PYTHONPATH`` reads
    its own data even when another checkout is installed in editable mode.
    """
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "data").is_dir():
        return checkout / "data"
    return resources.files(DATA_PACKAGE)


def load_data(name: str, directory: str | Path | None = None) -> dict:
    """Load ``<name>.json`` from :func:`data_directory` (or from ``directory``) as a dict.

    Raises
    ------
    FileNotFoundError
        When the file does not exist (the message lists the available files).
    ValueError
        When the file is not valid JSON (the message gives line and column) or not UTF-8 text.
    TypeError
        When ``name`` is not a non-empty str or ``directory`` not a str or Path.
    """
    if not isinstance(name, str) or not name:
        raise TypeError(f"data file name must be a non-empty str (the file's name without .json); got {name!r}")
    if directory is not None and not isinstance(directory, (str, Path)):
        raise TypeError(f"directory must be a str or Path (a folder holding <name>.json); got {directory!r}")
    folder = Path(directory) if directory is not None else data_directory()
    path = folder.joinpath(f"{name}.json")
    if not path.is_file():
        available = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")) if folder.is_dir() else []
        raise FileNotFoundError(f"data file {path} not found; available: {', '.join(available) or 'none'}")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(
            f"data file {path} is not valid JSON: {err.msg} at line {err.lineno}, column {err.colno}"
        ) from None
    except UnicodeDecodeError as err:
        raise ValueError(
            f"data file {path} is not UTF-8 text: byte {err.object[err.start]:#04x} at offset {err.start}"
        ) from None


def field(data: dict, *keys: str, source: str = "data file"):
    """``data[k1][k2]...``; a missing key raises :class:`~dynopt_lite.validation.MissingFieldError`
    (a ValueError and a KeyError) naming the missing path."""
    value = data
    for depth, key in enumerate(keys):
        if not isinstance(value, dict) or key not in value:
            raise MissingFieldError(f"{source}: missing field {'.'.join(keys[: depth + 1])!r}")
        value = value[key]
    return value
