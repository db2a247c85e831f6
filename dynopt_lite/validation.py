"""Input checks with messages that name the offending field and the allowed values."""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np


def check_choice(field: str, value, allowed: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise a ValueError listing them."""
    allowed = list(allowed)
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{field} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")
    return value


def check_finite_scalar(field: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float; reject non-numbers, NaN, infinities and (optionally) signs."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{field} must be a real number; got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{field} must be finite; got {value}")
    if positive and value <= 0:
        raise ValueError(f"{field} must be > 0; got {value}")
    if nonnegative and value < 0:
        raise ValueError(f"{field} must be >= 0; got {value}")
    return value


def check_array(field: str, value, shape: tuple[int, ...], *, allow_inf: bool = False) -> np.ndarray:
    """Return ``value`` as a float array of exactly ``shape``; reject NaN (and infinities unless allowed)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{field} must be an array of real numbers with shape {shape}; got {value!r}") from None
    if array.shape == () and shape != ():
        array = np.full(shape, float(array))
    if array.shape != shape:
        raise ValueError(f"{field} must have shape {shape}; got shape {array.shape}")
    if np.isnan(array).any():
        raise ValueError(f"{field} contains NaN")
    if not allow_inf and np.isinf(array).any():
        raise ValueError(f"{field} must be finite; got {array}")
    return array


def check_bounds(field: str, lower, upper, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Return (lower, upper) as arrays of ``shape``; infinities allowed, lower <= upper required."""
    lower = check_array(f"{field} lower bound", lower, shape, allow_inf=True)
    upper = check_array(f"{field} upper bound", upper, shape, allow_inf=True)
    bad = np.flatnonzero(np.ravel(lower) > np.ravel(upper))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{field}: lower bound {np.ravel(lower)[i]} is above upper bound {np.ravel(upper)[i]} (entry {i})"
        )
    return lower, upper


def check_nodes(nodes, minimum: int = 3) -> int:
    """Number of grid points N + 1; at least ``minimum``."""
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)):
        raise TypeError(f"nodes must be an integer (number of grid points, N + 1); got {nodes!r}")
    if nodes < minimum:
        raise ValueError(f"nodes must be >= {minimum} (number of grid points, N + 1); got {nodes}")
    return int(nodes)


def check_int(field: str, value, minimum: int) -> int:
    """Return ``value`` as an int if it is an integer >= ``minimum`` (TypeError / ValueError otherwise)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{field} must be an integer >= {minimum}; got {type(value).__name__} {value!r}")
    if value < minimum:
        raise ValueError(f"{field} must be an integer >= {minimum}; got {value}")
    return int(value)


def check_keys(what: str, keys: Iterable, allowed: Iterable[str], where: str = "") -> None:
    """Raise a ValueError naming the first of ``keys`` that is not in ``allowed`` (with close names):
    ``unknown <what> 'key'<where> (did you mean ...?); allowed: ...``."""
    allowed = list(allowed)
    for key in keys:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=3, cutoff=0.6)
            hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
            raise ValueError(f"unknown {what} {key!r}{where}{hint}; allowed: {', '.join(allowed) or 'none'}")


class MissingFieldError(KeyError, ValueError):
    """A required field is missing from input data (a data file's dict).

    A ValueError, as every bad input gets (README, "Bad input and failures"), and a KeyError, as a missing
    mapping key is.
    Its ``str`` is the plain message (a KeyError's would be quoted).
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


_PACKAGE = Path(__file__).resolve().parent


def caller_stacklevel() -> int:
    """The ``stacklevel`` of :func:`warnings.warn` that names the first frame outside dynopt_lite
    (the user's call), counted from the function that calls this one."""
    frame, level = sys._getframe(1), 1
    while frame is not None and Path(frame.f_code.co_filename).resolve().is_relative_to(_PACKAGE):
        frame, level = frame.f_back, level + 1
    return level
