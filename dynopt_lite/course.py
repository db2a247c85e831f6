"""Switches and self-checks for the lessons: a fast mode for CI, and :func:`check` for the exercises.

Every lesson notebook imports this module and sizes its sweeps with :func:`grid`, so the whole
course can be re-run quickly under test:

    DYNOPT_LITE_FAST=1 python -m pytest --nbval-lax lessons

Under the flag a sweep keeps only the values the lesson's assertions need (for example the two
finest grids of a convergence study); without it the lesson runs the full sweep. Numbers that a
lesson asserts must hold in both modes.

Self-checks. Each exercise of a lesson is registered under a name ``"NN.k"`` (lesson NN, exercise k)
with a function that computes its reference answer with the library (never a typed constant), a
tolerance and a hint. A student passes an answer and learns whether it is right, without the answer
being revealed:

    >>> from dynopt_lite.course import check
    >>> check("04.3", "cd")                      # doctest: +SKIP
    04.3: right.

The reference functions live in :mod:`dynopt_lite.exercises`; a reference is computed on the first
:func:`check` of its exercise and kept for the session.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

#: True when the environment variable ``DYNOPT_LITE_FAST`` is exactly ``"1"`` (read at import).
FAST: bool = os.environ.get("DYNOPT_LITE_FAST") == "1"


def grid(full: T, fast: T) -> T:
    """``fast`` when the lessons run in fast mode (:data:`FAST`), otherwise ``full``.

    Parameters
    ----------
    full : any
        The value for an ordinary run (e.g. the node counts ``(51, 101, 201, 401)`` of a sweep).
    fast : any
        The value under ``DYNOPT_LITE_FAST=1`` (e.g. ``(101, 201)``).

    Examples
    --------
    >>> from dynopt_lite.course import grid
    >>> nodes = grid(full=(51, 101, 201, 401), fast=(101, 201))
    """
    return fast if FAST else full


# -- self-checks -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Exercise:
    """One registered exercise: what to pass, how to compute the reference, how close is right.

    Attributes
    ----------
    name : str
        ``"NN.k"``: lesson NN, exercise k.
    asks : str
        What the student passes to :func:`check` (the quantity, its unit and its form).
    reference : callable
        No arguments; returns the reference answer computed by the library.
    rtol, atol : float
        A numeric answer is right when ``|answer - reference| <= atol + rtol |reference|``, entry by
        entry; strings compare without case, booleans and integers exactly when both tolerances are 0.
    hint : str
        Shown with a wrong answer; never contains the reference value.
    """

    name: str
    asks: str
    reference: Callable[[], Any]
    rtol: float
    atol: float
    hint: str


@dataclass(frozen=True)
class CheckResult:
    """The verdict of :func:`check`: ``correct`` and a ``message`` that never shows the reference."""

    name: str
    correct: bool
    message: str

    def __bool__(self) -> bool:
        return self.correct

    def __repr__(self) -> str:
        return self.message

    def _repr_html_(self) -> str:
        colour = "#1a7f37" if self.correct else "#b35900"
        return f'<span style="color:{colour}">{self.message}</span>'


#: The registered exercises by name (filled by :mod:`dynopt_lite.exercises` through :func:`exercise`).
EXERCISES: dict[str, Exercise] = {}
_REFERENCES: dict[str, Any] = {}


def exercise(name: str, asks: str, hint: str, rtol: float = 0.0, atol: float = 0.0):
    """Decorator: register the decorated function as the reference of exercise ``name``.

    Parameters
    ----------
    name : str
        ``"NN.k"``; registering a name twice is a ValueError.
    asks : str
        What the student passes (shown by :func:`describe` and with an answer of the wrong shape).
    hint : str
        Shown with a wrong answer; it must not contain the answer.
    rtol, atol : float
        Relative and absolute tolerances (see :class:`Exercise`).
    """
    if not isinstance(name, str) or name.count(".") != 1:
        raise ValueError(f"exercise name must look like 'NN.k'; got {name!r}")
    if rtol < 0 or atol < 0:
        raise ValueError(f"rtol and atol of exercise {name} must be >= 0; got {rtol}, {atol}")

    def register(function: Callable[[], Any]) -> Callable[[], Any]:
        if name in EXERCISES:
            raise ValueError(f"exercise {name} is registered twice")
        EXERCISES[name] = Exercise(name, asks, function, float(rtol), float(atol), hint)
        return function

    return register


def _registry() -> dict[str, Exercise]:
    from . import exercises  # noqa: F401  (registers the exercises on first use)

    return EXERCISES


def exercise_names() -> list[str]:
    """The names of all registered exercises, in lesson order."""
    return sorted(_registry(), key=lambda name: tuple(name.split(".")))


def describe(name: str) -> str:
    """What exercise ``name`` asks you to pass to :func:`check`."""
    return _lookup(name).asks


def _lookup(name: str) -> Exercise:
    registry = _registry()
    if name not in registry:
        raise ValueError(f"unknown exercise {name!r}; the registered exercises are: {', '.join(exercise_names())}")
    return registry[name]


def reference_answer(name: str):
    """The reference answer of exercise ``name`` (computed once per session). For tests and instructors."""
    if name not in _REFERENCES:
        _REFERENCES[name] = _lookup(name).reference()
    return _REFERENCES[name]


def _flatten(value, path=()):
    """(path, leaf) pairs of numbers, strings and booleans from scalars, sequences, arrays and dicts."""
    if isinstance(value, dict):
        return [pair for key in sorted(value, key=str) for pair in _flatten(value[key], path + (str(key),))]
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [pair for i, item in enumerate(value) for pair in _flatten(item, path + (i,))]
    return [(path, value)]


def _leaf_matches(answer, expected, rtol: float, atol: float) -> bool:
    if isinstance(expected, str):
        return isinstance(answer, str) and answer.strip().lower() == expected.strip().lower()
    if isinstance(expected, (bool, np.bool_)):
        return isinstance(answer, (bool, np.bool_)) and bool(answer) == bool(expected)
    if isinstance(answer, (str, bool, np.bool_)):
        return False
    try:
        a, e = float(answer), float(expected)
    except (TypeError, ValueError):
        return False
    return bool(np.isfinite(a)) and abs(a - e) <= atol + rtol * abs(e)


def check(name: str, answer) -> CheckResult:
    """Is ``answer`` right for exercise ``name``? The message says right or not yet, with a hint.

    The reference is computed by the library (see :mod:`dynopt_lite.exercises`) and never shown.

    Parameters
    ----------
    name : str
        The exercise, ``"NN.k"`` (lesson NN, exercise k); an unknown name is a ValueError that lists
        the registered names.
    answer : number, str, bool, sequence, array or dict
        Of the form the exercise asks for (:func:`describe`). ``...`` (or None) only says what to
        pass, without computing the reference: the lessons' check cells start that way.

    Returns
    -------
    CheckResult
        ``bool(result)`` is the verdict; it displays its message in a notebook.
    """
    entry = _lookup(name)
    if answer is None or answer is Ellipsis:
        return CheckResult(name, False, f"{name}: replace ... by {entry.asks}.")
    expected = _flatten(reference_answer(name))
    given = _flatten(answer)
    if len(given) != len(expected):
        return CheckResult(
            name,
            False,
            f"{name}: not yet: expected {entry.asks} ({len(expected)} value(s)); got {len(given)} value(s).",
        )
    correct = all(
        path_a == path_e and _leaf_matches(a, e, entry.rtol, entry.atol)
        for (path_a, a), (path_e, e) in zip(given, expected)
    )
    if correct:
        return CheckResult(name, True, f"{name}: right.")
    return CheckResult(name, False, f"{name}: not yet. Hint: {entry.hint}")
