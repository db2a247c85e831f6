"""The report's formulations, one module each, selected by name."""
from __future__ import annotations

from ..validation import check_choice
from .cd import CD
from .tr import TR

SIMULTANEOUS = {"tr": TR, "cd": CD}
FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")


def get_formulation(name: str):
    """The formulation class registered under ``name``."""
    check_choice("formulation", name, FORMULATIONS)
    if name not in SIMULTANEOUS:
        raise ValueError(f"formulation {name!r} is not available yet")
    return SIMULTANEOUS[name]
