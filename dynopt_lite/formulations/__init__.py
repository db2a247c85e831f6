"""The report's formulations, one module each, selected by name.

| name         | module        | report section | variables                         | order (q at nodes) |
|--------------|---------------|----------------|-----------------------------------|--------------------|
| conventional | conventional  | 4              | design only (Newmark inside)      | 2                  |
| tr           | tr            | 5.1            | q, qd at nodes                    | 2                  |
| hs           | hs            | 5.2            | q, qd at nodes and midpoints      | 4                  |
| cd           | cd            | 6.1            | q at nodes (+ 2 fictitious)       | 2                  |
| newmark      | newmark       | 6.2            | q, qd, qdd at nodes               | 2                  |
| hermite      | hermite       | 6.3            | q, qd at nodes (cubic Hermite)    | see module         |
| spline       | spline        | 6.4            | cubic B-spline control points     | see module         |
"""
from __future__ import annotations

from importlib import import_module

from ..validation import check_choice

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
_CLASSES = {"tr": "TR", "hs": "HS", "cd": "CD", "newmark": "Newmark", "hermite": "Hermite",
            "spline": "Spline"}
SIMULTANEOUS = tuple(_CLASSES)


def get_formulation(name: str):
    """The Transcription class of the simultaneous formulation ``name``."""
    check_choice("formulation", name, SIMULTANEOUS)
    return getattr(import_module(f"{__name__}.{name}"), _CLASSES[name])
