"""Input checks with messages that name the offending field and the allowed values."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable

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


#: what ``nodes`` may be, for the messages of :func:`check_nodes` and :func:`node_times`
NODES_ALLOWED = "an integer (number of grid points, N + 1) or an increasing array of times from 0 to T, s"


def _grid_array(nodes, minimum: int) -> np.ndarray:
    """``nodes`` as a 1-D float array of at least ``minimum`` distinct increasing finite times."""
    try:
        times = np.asarray(nodes, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"nodes must be {NODES_ALLOWED}; got {nodes!r}") from None
    if times.ndim != 1:
        raise ValueError(f"nodes must be {NODES_ALLOWED}; got an array of shape {times.shape}")
    if times.size < minimum:
        raise ValueError(f"nodes must hold >= {minimum} times (grid points, N + 1); got {times.size}")
    if not np.all(np.isfinite(times)):
        raise ValueError(f"nodes must be {NODES_ALLOWED}; got NaN or infinite times")
    steps = np.diff(times)
    if np.any(steps == 0):
        k = int(np.flatnonzero(steps == 0)[0])
        raise ValueError(
            f"nodes must be {NODES_ALLOWED}; got the repeated time {times[k]:.6g} s (entries {k}, {k + 1})"
        )
    if np.any(steps < 0):
        k = int(np.flatnonzero(steps < 0)[0])
        raise ValueError(
            f"nodes must be {NODES_ALLOWED}; got a decreasing step from {times[k]:.6g} to {times[k + 1]:.6g} s "
            f"(entries {k}, {k + 1})"
        )
    return times


def check_nodes(nodes, minimum: int = 3) -> int:
    """Number of grid points N + 1 of ``nodes`` (an integer, or an increasing array of times whose
    ends :func:`node_times` checks against the horizon); at least ``minimum``."""
    if isinstance(nodes, bool):
        raise TypeError(f"nodes must be {NODES_ALLOWED}; got {nodes!r}")
    if isinstance(nodes, (int, np.integer)):
        if nodes < minimum:
            raise ValueError(f"nodes must be >= {minimum} (number of grid points, N + 1); got {nodes}")
        return int(nodes)
    if np.ndim(nodes) == 0 or isinstance(nodes, str):
        raise TypeError(f"nodes must be {NODES_ALLOWED}; got {nodes!r}")
    return int(_grid_array(nodes, minimum).size)


def node_times(nodes, horizon: float, minimum: int = 3) -> np.ndarray:
    """The grid's times t_0 = 0 < t_1 < ... < t_N = T (s) from ``nodes``: ``nodes`` uniform points
    for an integer, else the array itself, which must start at 0 and end at the horizon ``T``
    (within 1e-12 T; the ends are then set exactly)."""
    if isinstance(nodes, bool) or np.ndim(nodes) == 0 or isinstance(nodes, str):
        return np.linspace(0.0, horizon, check_nodes(nodes, minimum))
    times = _grid_array(nodes, minimum).copy()
    slack = 1e-12 * horizon
    if abs(times[0]) > slack:
        raise ValueError(f"nodes must be {NODES_ALLOWED}; the first time is {times[0]:.6g} s, not 0")
    if abs(times[-1] - horizon) > slack:
        raise ValueError(f"nodes must be {NODES_ALLOWED}; the last time is {times[-1]:.6g} s, not T = {horizon:.6g} s")
    times[0], times[-1] = 0.0, horizon
    if times[1] <= 0.0 or times[-2] >= horizon:
        raise ValueError(f"nodes must be {NODES_ALLOWED}; got repeated times at an end of the grid")
    return times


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
