"""No stray warnings: a lesson shows a library warning only where the warning is its point, and says so.

A lesson's first code cell calls :func:`watch_warnings`; from then on every warning that a cell raises
is still shown, and also recorded, as *intended* when it is raised inside a ``with
intended_warnings(pattern):`` block whose pattern matches its message, as *stray* otherwise. The
lesson's last cell asserts ``stray_warnings() == []``, so a warning the lesson does not declare fails
the lesson under test. Warnings raised outside a cell's execution (a widget's callback after the
student moved a slider) are not recorded: what a student does with a widget cannot fail a lesson.
"""

from __future__ import annotations

import re
import warnings
from contextlib import contextmanager

try:
    from IPython import get_ipython
except ImportError:  # plain Python: every warning counts
    get_ipython = None


class WarningWatch:
    """The warnings of one session's cells: ``stray`` and ``intended`` messages, in order."""

    def __init__(self):
        self.stray: list[str] = []
        self.intended: list[str] = []
        self._patterns: list[str] = []
        self._in_cell = True
        self._original = None

    @property
    def installed(self) -> bool:
        """True once :meth:`install` has hooked ``warnings.showwarning``."""
        return self._original is not None

    def install(self) -> WarningWatch:
        """Record every warning shown from now on; in IPython only while a cell runs. Idempotent."""
        if self.installed:
            return self
        self._original = warnings.showwarning
        warnings.showwarning = self._show
        shell = _ipython()
        if shell is not None:  # installed from a running cell: recording until that cell ends
            shell.events.register("pre_run_cell", self._enter)
            shell.events.register("post_run_cell", self._leave)
        return self

    def _enter(self, info=None) -> None:
        self._in_cell = True

    def _leave(self, result=None) -> None:
        self._in_cell = False

    def _show(self, message, category, filename, lineno, file=None, line=None) -> None:
        text = f"{category.__name__}: {message}"
        if any(re.search(pattern, str(message)) for pattern in self._patterns):
            self.intended.append(text)
        elif self._in_cell:
            self.stray.append(text)
        self._original(message, category, filename, lineno, file, line)

    @contextmanager
    def expect(self, pattern: str):
        """Within the block, warnings whose message matches the regular expression ``pattern`` are intended."""
        if not isinstance(pattern, str) or not pattern:
            raise ValueError(f"intended_warnings takes a non-empty regular expression; got {pattern!r}")
        re.compile(pattern)
        self._patterns.append(pattern)
        try:
            yield self
        finally:
            self._patterns.remove(pattern)


def _ipython():
    return None if get_ipython is None else get_ipython()


#: The watch of this session.
WATCH = WarningWatch()


def watch_warnings() -> WarningWatch:
    """Start recording the warnings of the cells that follow (a lesson's first code cell calls it)."""
    return WATCH.install()


def intended_warnings(pattern: str):
    """Context manager: a warning whose message matches ``pattern`` is the point of the block, not stray."""
    return WATCH.expect(pattern)


def stray_warnings() -> list[str]:
    """The warnings recorded since :func:`watch_warnings` that no :func:`intended_warnings` declared."""
    return list(WATCH.stray)
