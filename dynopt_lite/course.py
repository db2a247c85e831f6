"""Switches for the lessons: a fast mode for CI.

Every lesson notebook imports this module and sizes its sweeps with :func:`grid`, so the whole
course can be re-run quickly under test:

    DYNOPT_LITE_FAST=1 python -m pytest --nbval-lax lessons

Under the flag a sweep keeps only the values the lesson's assertions need (for example the two
finest grids of a convergence study); without it the lesson runs the full sweep. Numbers that a
lesson asserts must hold in both modes.
"""
from __future__ import annotations

import os
from typing import TypeVar

T = TypeVar("T")

#: True when the environment variable ``DYNOPT_LITE_FAST`` is exactly ``"1"`` (read at import).
FAST: bool = os.environ.get("DYNOPT_LITE_FAST") == "1"


def grid(full: T, fast: T) -> T:
    """``fast`` when the lessons run in fast mode (:data:`FAST`), otherwise ``full``.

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
