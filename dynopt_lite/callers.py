"""Where a warning of the library points: the line of the user's code that led to it.

A check deep inside a solve (the grid resolution of :mod:`dynopt_lite.gridcheck`, say) is reached by
different paths: ``dl.solve`` called from a notebook cell, the comparison harness, a widget's re-solve.
A fixed ``stacklevel`` names the right line on one path only; :func:`outside_stacklevel` counts the
frames instead, so that the warning names the first line outside the package (a notebook cell, a
test, a script) whatever path led to it. When that line belongs to an installed library or the
standard library (a widget's event dispatch, the interpreter's ``-m`` runner calling back into the
package), the warning names the package's outermost line instead, the one that library called.
"""

from __future__ import annotations

import os
import sys
import sysconfig

#: The folder of the package: frames of files below it are the library's own.
PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep
#: Folders of the standard library and of installed packages: frames there are not the user's code.
LIBRARY_DIRS = tuple(
    sorted({os.path.abspath(sysconfig.get_paths()[key]) + os.sep for key in ("stdlib", "purelib", "platlib")})
)

__all__ = ["PACKAGE_DIR", "LIBRARY_DIRS", "outside_stacklevel"]


def _is_library(filename: str) -> bool:
    return filename.startswith("<frozen ") or os.path.abspath(filename).startswith(LIBRARY_DIRS)


def outside_stacklevel() -> int:
    """The ``stacklevel`` for :func:`warnings.warn`, called by the function that calls this one,
    that attributes the warning to the first frame outside ``dynopt_lite`` (1: the calling function
    itself, when it is not in the package), or to the package's outermost frame when that first
    frame outside is library code."""
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(PACKAGE_DIR):
        frame, level = frame.f_back, level + 1
    if frame is not None and level > 1 and _is_library(frame.f_code.co_filename):
        return level - 1
    return level
