"""Thin ipywidgets panels over library functions, for the lessons (presentation only).

One module per subject; each imports :mod:`.base` and the library, never another panel module:

    base         the Panel, the shared status line, the warm-then-cold re-solve, progress bars
    oscillator   lesson 01: designing the isolator by hand; re-solving it as the limit moves
    methods      lessons 02-06 and 10: finite-difference steps, Jacobian sparsity and error,
                 stability against omega h, scaling and solvers, choosing a formulation
    suspension   lesson 07: re-solving the suspension design
    arm          lesson 08: re-solving the lift
    gait         lesson 09: re-solving the walking step

The progress bar is used by most lessons and is importable from the package itself.
"""
from .base import Panel, Progress, progress_bar, track

__all__ = ["Panel", "Progress", "progress_bar", "track"]
