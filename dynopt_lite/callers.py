"""Where a warning of the library points: the first line of the caller's code, outside the package.

A check deep inside a solve (the grid resolution of :mod:`dynopt_lite.gridcheck`, say) is reached by
different paths: ``dl.solve`` called from a notebook cell, the comparison harness, a widget's re-solve.
A fixed ``stacklevel`` names the right line on one path only; :func:`outside_stacklevel` counts the
frames instead, so that the warning names the user's line (a notebook cell, a test, a script) whatever
path led to it.
"""

from __future__ import annotations

import os
import sys

#: The folder of the package: frames of files below it are the library's own.
PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep

__all__ = ["PACKAGE_DIR", "outside_stacklevel"]


def outside_stacklevel() -> int:
    """The ``stacklevel`` for :func:`warnings.warn`, called by the function that calls this one,
    that attributes the warning to the first frame outside ``dynopt_lite`` (1: the calling function
    itself, when it is not in the package)."""
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(PACKAGE_DIR):
        frame, level = frame.f_back, level + 1
    return level
