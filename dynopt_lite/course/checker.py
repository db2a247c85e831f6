"""The exercise checker of the lessons: :class:`Exercise`, the :class:`Registry` and the verdicts of a check.

This module knows no lesson. The references live in one module per lesson
(:mod:`dynopt_lite.course.lesson_00` ... ``lesson_12``), each listing its exercises in ``EXERCISES``;
:class:`Registry` imports a lesson's module only when an exercise of that lesson is first asked for, so
importing the course (for ``grid`` in every lesson's first cell) solves nothing.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

NAME = re.compile(r"^(\d\d)\.(\d+)$")


@dataclass(frozen=True)
class Exercise:
    """One exercise: what to pass, how to compute the reference, how close is right.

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
    inputs : callable, optional
        For an exercise whose answer is a *function* the student writes: ``inputs(rng)`` draws one
        random argument tuple, and ``reference()`` returns the library's own function of the same
        arguments; the check calls both on ``trials`` draws and compares their results entry by entry.
        A value in place of a function is wrong, whatever it is.
    trials : int
        How many random argument tuples a function answer is tried on.
    """

    name: str
    asks: str
    reference: Callable[[], Any]
    rtol: float
    atol: float
    hint: str
    inputs: Callable[[np.random.Generator], tuple] | None = None
    trials: int = 5

    def __post_init__(self):
        if not isinstance(self.name, str) or not NAME.match(self.name):
            raise ValueError(f"exercise name must look like 'NN.k'; got {self.name!r}")
        if self.rtol < 0 or self.atol < 0:
            raise ValueError(f"rtol and atol of exercise {self.name} must be >= 0; got {self.rtol}, {self.atol}")


def exercise(name: str, asks: str, hint: str, rtol: float = 0.0, atol: float = 0.0, inputs=None, trials: int = 5):
    """Decorator: make the decorated reference function an :class:`Exercise` (registering nothing).

    Parameters
    ----------
    name : str
        ``"NN.k"``; anything else is a ValueError.
    asks : str
        What the student passes (shown by ``describe`` and with an answer of the wrong shape).
    hint : str
        Shown with a wrong answer; it must not contain the answer.
    rtol, atol : float
        Relative and absolute tolerances (see :class:`Exercise`); negative is a ValueError.
    inputs, trials
        For a function answer (see :class:`Exercise`).
    """
    Exercise(name, asks, lambda: None, float(rtol), float(atol), hint, inputs, trials)  # validates now

    def make(function: Callable[[], Any]) -> Exercise:
        return Exercise(name, asks, function, float(rtol), float(atol), hint, inputs, trials)

    return make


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


class Registry:
    """The exercises by name, read lazily from the modules ``<package>.lesson_NN``.

    Parameters
    ----------
    package : str
        The package whose ``lesson_NN`` modules each hold a tuple ``EXERCISES`` of :class:`Exercise`.
    """

    def __init__(self, package: str):
        self.package = package
        self.exercises: dict[str, Exercise] = {}
        self.references: dict[str, Any] = {}
        self._loaded: set[str] = set()

    def lessons(self) -> list[str]:
        """The lesson numbers ``"NN"`` that have a reference module."""
        path = importlib.import_module(self.package).__path__
        return sorted(m.name[7:] for m in pkgutil.iter_modules(path) if re.fullmatch(r"lesson_\d\d", m.name))

    def load(self, lesson: str) -> None:
        """Register the exercises of lesson ``"NN"`` (once; a lesson without a module has none)."""
        if lesson in self._loaded or lesson not in self.lessons():
            return
        self._loaded.add(lesson)
        module = importlib.import_module(f"{self.package}.lesson_{lesson}")
        self.register(module.EXERCISES)

    def register(self, exercises: Iterable[Exercise]) -> None:
        """Add exercises; a name registered twice (or not ``"NN.k"``) is a ValueError."""
        for entry in exercises:
            if not isinstance(entry, Exercise):
                raise TypeError(f"register takes Exercise objects; got {type(entry).__name__}")
            self.load(entry.name[:2])
            if entry.name in self.exercises:
                raise ValueError(f"exercise {entry.name} is registered twice")
            self.exercises[entry.name] = entry

    def names(self) -> list[str]:
        """The names of all exercises, in lesson order."""
        for lesson in self.lessons():
            self.load(lesson)
        return sorted(self.exercises, key=lambda name: tuple(int(part) for part in name.split(".")))

    def lookup(self, name: str) -> Exercise:
        """The exercise ``name``; an unknown name is a ValueError that lists the registered names."""
        if isinstance(name, str) and NAME.match(name):
            self.load(name[:2])
        if name not in self.exercises:
            raise ValueError(f"unknown exercise {name!r}; the registered exercises are: {', '.join(self.names())}")
        return self.exercises[name]

    def reference(self, name: str):
        """The reference answer of exercise ``name``, computed once per session."""
        if name not in self.references:
            self.references[name] = self.lookup(name).reference()
        return self.references[name]

    def check(self, name: str, answer) -> CheckResult:
        """See :func:`dynopt_lite.course.check`."""
        entry = self.lookup(name)
        if answer is None or answer is Ellipsis:
            return CheckResult(name, False, f"{name}: replace ... by {entry.asks}.")
        if entry.inputs is not None:
            return function_verdict(entry, answer, self.reference(name))
        return verdict(entry, answer, self.reference(name))


def flatten(value, path=()):
    """(path, leaf) pairs of numbers, strings and booleans from scalars, sequences, arrays and dicts."""
    if isinstance(value, dict):
        return [pair for key in sorted(value, key=str) for pair in flatten(value[key], path + (str(key),))]
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [pair for i, item in enumerate(value) for pair in flatten(item, path + (i,))]
    return [(path, value)]


def leaf_matches(answer, expected, rtol: float, atol: float) -> bool:
    """One leaf: strings without case, booleans exactly, numbers within ``atol + rtol |expected|``."""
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


def verdict(entry: Exercise, answer, reference) -> CheckResult:
    """Compare ``answer`` with ``reference`` leaf by leaf; the message never shows the reference."""
    expected, given = flatten(reference), flatten(answer)
    name = entry.name
    if len(given) != len(expected):
        return CheckResult(
            name,
            False,
            f"{name}: not yet: expected {entry.asks} ({len(expected)} value(s)); got {len(given)} value(s).",
        )
    correct = all(
        path_a == path_e and leaf_matches(a, e, entry.rtol, entry.atol)
        for (path_a, a), (path_e, e) in zip(given, expected)
    )
    if correct:
        return CheckResult(name, True, f"{name}: right.")
    return CheckResult(name, False, f"{name}: not yet. Hint: {entry.hint}")


def function_verdict(entry: Exercise, answer, library_function, rng=None) -> CheckResult:
    """Call the student's function and the library's on the same random arguments and compare.

    Parameters
    ----------
    entry : Exercise
        With ``inputs`` set.
    answer : callable
        The student's function; anything else (a value computed once, say) is wrong.
    library_function : callable
        The library's own rows or recursion for the same arguments.
    rng : numpy.random.Generator, optional
        Default: a fresh generator, so every check draws new points.
    """
    name = entry.name
    if not callable(answer):
        return CheckResult(name, False, f"{name}: not yet: pass your function itself ({entry.asks}), not a value.")
    rng = np.random.default_rng() if rng is None else rng
    for _ in range(entry.trials):
        arguments = entry.inputs(rng)
        expected = np.ravel(np.asarray(library_function(*arguments), dtype=float))
        try:
            given = np.ravel(np.asarray(answer(*arguments), dtype=float))
        except Exception as error:  # the student's code: report, do not raise
            return CheckResult(name, False, f"{name}: not yet: your function raised {type(error).__name__}: {error}")
        if given.shape != expected.shape:
            return CheckResult(
                name, False, f"{name}: not yet: your function returned {given.size} values, expected {expected.size}."
            )
        if not np.all(np.isfinite(given)) or not np.allclose(given, expected, rtol=entry.rtol, atol=entry.atol):
            return CheckResult(name, False, f"{name}: not yet (on random inputs). Hint: {entry.hint}")
    return CheckResult(name, True, f"{name}: right, on {entry.trials} random inputs.")
