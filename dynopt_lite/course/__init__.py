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

from .checker import FAST, CheckResult, Exercise, Registry, exercise, grid

__all__ = [
    "FAST",
    "CheckResult",
    "Exercise",
    "REGISTRY",
    "check",
    "describe",
    "exercise",
    "exercise_names",
    "grid",
    "reference_answer",
    "register",
]

#: The exercises of the lessons of this package, loaded lesson by lesson on first use.
REGISTRY = Registry(__name__)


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
        the registered names.
    answer : number, str, bool, sequence, array or dict
        Of the form the exercise asks for (:func:`describe`). ``...`` (or None) only says what to
        pass, without computing the reference: the lessons' check cells start that way.

    Returns
    -------
    CheckResult
        ``bool(result)`` is the verdict; it displays its message in a notebook.
    """
    return REGISTRY.check(name, answer)
