"""The course: the fast-mode switch :func:`grid` and the self-checks of the lessons' exercises.

Each exercise of a lesson has a name ``"NN.k"`` (lesson NN, exercise k) and a function that computes
its reference answer with the library (never a typed constant), a tolerance and a hint. A student
passes an answer and learns whether it is right, without the answer being revealed:

    >>> from dynopt_lite.course import check
    >>> check("04.3", "cd")                      # doctest: +SKIP
    04.3: right.

Dependencies run one way: :mod:`~dynopt_lite.course.checker` knows no lesson; each module
``lesson_NN`` imports the library and the checker and lists its exercises in ``EXERCISES``; the
registry below reads a lesson's module on the first check of one of its exercises, and computes a
reference once per session.
"""

from __future__ import annotations

import os
from typing import TypeVar

from .checker import CheckResult, Exercise, Registry, exercise
from .predictions import Predictions, Revealed
from .warnings_watch import intended_warnings, stray_warnings, watch_warnings

__all__ = [
    "FAST",
    "CheckResult",
    "Exercise",
    "PREDICTIONS",
    "REGISTRY",
    "check",
    "describe",
    "exercise",
    "exercise_names",
    "grid",
    "intended_warnings",
    "reference_answer",
    "reveal",
    "register",
    "stray_warnings",
    "watch_warnings",
]

T = TypeVar("T")

#: True when the environment variable ``DYNOPT_LITE_FAST`` is exactly ``"1"`` (read at import).
FAST: bool = os.environ.get("DYNOPT_LITE_FAST") == "1"


def grid(full: T, fast: T) -> T:
    """``fast`` when the lessons run in fast mode (:data:`FAST`), otherwise ``full``.

    Every lesson sizes its sweeps with it, so the whole course can be re-run quickly under test
    (``DYNOPT_LITE_FAST=1 python -m pytest --nbval-lax lessons``): under the flag a sweep keeps only
    the values the lesson's assertions need; without it the lesson runs the full sweep. Numbers that
    a lesson asserts must hold in both modes.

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


#: The exercises of the lessons of this package, loaded lesson by lesson on first use.
REGISTRY = Registry(__name__)

#: The predictions recorded in this session (``check("NN.pk", value)``).
PREDICTIONS = Predictions()


def register(*exercises: Exercise) -> None:
    """Add exercises to the course (an instructor's own); a name registered twice is a ValueError."""
    REGISTRY.register(exercises)


def exercise_names() -> list[str]:
    """The names of all exercises, in lesson order."""
    return REGISTRY.names()


def describe(name: str) -> str:
    """What exercise ``name`` asks you to pass to :func:`check`."""
    return REGISTRY.lookup(name).asks


def reference_answer(name: str):
    """The reference answer of exercise ``name`` (computed once per session). For tests and instructors."""
    return REGISTRY.reference(name)


def check(name: str, answer) -> CheckResult:
    """Is ``answer`` right for exercise ``name``? The message says right or not yet, with a hint.

    Parameters
    ----------
    name : str
        The exercise, ``"NN.k"`` (lesson NN, exercise k); an unknown name is a ValueError that lists
        the registered names. A prediction, ``"NN.pk"``, is recorded instead of checked: it is
        compared with the measurement by :func:`reveal`, after the lesson measures it.
    answer : number, str, bool, sequence, array or dict
        Of the form the exercise asks for (:func:`describe`). ``...`` (or None) only says what to
        pass, without computing the reference: the lessons' check cells start that way.

    Returns
    -------
    CheckResult
        ``bool(result)`` is the verdict; it displays its message in a notebook.
    """
    if Predictions.is_prediction(name):
        return CheckResult(name, False, PREDICTIONS.record(name, answer))
    return REGISTRY.check(name, answer)


def reveal(name: str, measured) -> Revealed:
    """Show the prediction ``name`` recorded by :func:`check` beside the ``measured`` value.

    Parameters
    ----------
    name : str
        ``"NN.pk"``: lesson NN, prediction k; anything else is a ValueError.
    measured : any
        What the lesson measured; the lesson's own assert cells check it.
    """
    return PREDICTIONS.reveal(name, measured)
