"""Thin ipywidgets panels over library functions, for the lessons (presentation only).

One module per subject; each imports :mod:`.base` and the library, never another panel module:

    base         the Panel, the shared status line, the warm-then-cold re-solve, progress bars
    oscillator   lesson 01: designing the isolator by hand; re-solving it as the limit moves, with
                 the trade-off curve
    methods      lessons 02-07: finite-difference steps, Jacobian sparsity and error per formulation
                 and grid, stability against omega h
    solving      lessons 08 and 12: scaling and solvers; choosing a formulation (work and precision)
    suspension   lesson 09: re-solving the suspension design, with its re-simulation check
    arm          lesson 10: re-solving the lift
    gait         lesson 11: re-solving the walking step
    refinement   lesson 14: refining a solution's grid to a tolerance, with the estimate per interval

The progress bar is used by most lessons and is importable from the package itself.
"""

from .base import Panel, Progress, progress_bar, track

__all__ = ["Panel", "Progress", "progress_bar", "track"]
