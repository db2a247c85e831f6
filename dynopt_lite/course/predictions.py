"""Predictions that count: recorded before the lesson shows the answer, compared after it is measured.

A lesson asks for a prediction in a code cell, ``check("NN.pk", ...)``, placed before any cell that
shows the answer; the student replaces ``...`` by a value and runs the cell, which records it.
After the measurement, ``reveal("NN.pk", measured)`` shows the recorded prediction beside the
measured value. Cells that show a prediction's answer carry the marker ``shows: NN.pk`` (a ``#``
comment in code, an HTML comment in Markdown), and ``tests/course/test_course.py`` fails if a prediction
cell comes after a cell so marked.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

#: A prediction's name: lesson NN, prediction k.
PREDICTION = re.compile(r"^(\d\d)\.p(\d+)$")


@dataclass(frozen=True)
class Revealed:
    """What :meth:`Predictions.reveal` shows: the recorded prediction (None if none) and the measurement."""

    name: str
    predicted: Any
    measured: Any

    def __repr__(self) -> str:
        if self.predicted is None:
            return f"{self.name}: measured {self.measured!r} (no prediction recorded: run the prediction cell first)."
        return f"{self.name}: you predicted {self.predicted!r}; measured {self.measured!r}."


class Predictions:
    """The predictions of one session, by name ``"NN.pk"``."""

    def __init__(self):
        self.recorded: dict[str, Any] = {}

    @staticmethod
    def is_prediction(name) -> bool:
        """True for a name of the form ``"NN.pk"``."""
        return isinstance(name, str) and bool(PREDICTION.match(name))

    def record(self, name: str, value) -> str:
        """Record ``value`` as the prediction ``name`` (``...`` or None records nothing)."""
        if not self.is_prediction(name):
            raise ValueError(f"a prediction's name looks like 'NN.pk'; got {name!r}")
        if value is None or value is Ellipsis:
            return f"{name}: replace ... by your prediction before you run the cells that measure it."
        self.recorded[name] = value
        return f"{name}: prediction recorded; the lesson measures it below."

    def reveal(self, name: str, measured) -> Revealed:
        """The recorded prediction ``name`` beside the ``measured`` value."""
        if not self.is_prediction(name):
            raise ValueError(f"a prediction's name looks like 'NN.pk'; got {name!r}")
        return Revealed(name, self.recorded.get(name), measured)
