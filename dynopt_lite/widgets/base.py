"""The base of the lessons' panels: what every panel shares (presentation only).

    Panel              display, drawing into ``output``, error reporting in ``status``
    solve_status()     the status line of a solve: status, formulation, grid, iterations, time
    constraint_usage() the fraction of its limit each constraint group uses along a re-simulation
    WarmStart          re-solve a sequence of related problems: from the last successful optimum
                       (stretched to the new horizon), else from a cold guess
    solve_from_last()  that warm-then-cold re-solve as one function of explicit arguments
    progress_bar()     an IntProgress usable as a callback progress(done, total, label)
    track()            iterate while a progress bar counts

Every panel is an object that holds

* its widgets as attributes (sliders made by :func:`release_slider`: one computation per release),
* ``output``: an :class:`ipywidgets.Output` where the panel draws with Matplotlib,
* ``status``: an :class:`ipywidgets.HTML` line with what the last update found,
* ``widget``: the whole panel as one box (displaying the panel object displays this box),
* ``result``: what the last update computed, and ``update()``: the callback every widget triggers.

Panels compute nothing that the library does not: they call its functions and evaluate the problem's
own cost and constraint functions on the result. Tests drive them without a browser by setting
``.value``. The example panels (one module each) import this module and the library only, never each
other.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..api import solve
from ..events import Event
from ..guesses import time_scaled_guess
from ..problem import Problem, Response
from ..results import Solution, Verification

__all__ = [
    "Panel",
    "Progress",
    "WarmStart",
    "constraint_usage",
    "LABEL_STYLE",
    "escape",
    "nice_step",
    "progress_bar",
    "release_slider",
    "solve_from_last",
    "solve_status",
    "track",
]


#: Label style of the panels' controls: the whole description shown (labels carry their units).
LABEL_STYLE = {"description_width": "initial"}


def release_slider(kind, value, value_range, description: str, **options) -> w.ValueWidget:
    """A slider of ipywidgets class ``kind`` (FloatSlider, IntSlider, FloatLogSlider) over
    ``value_range = (min, max, step)`` that reports its value only on release
    (``continuous_update=False``: a panel recomputes once per release, not at every pixel of a drag),
    labelled in :data:`LABEL_STYLE`; ``options`` go to the widget (``readout_format``, ``base``)."""
    low, high, step = value_range
    return kind(
        value=value,
        min=low,
        max=high,
        step=step,
        description=description,
        continuous_update=False,
        style=LABEL_STYLE,
        **options,
    )


class Panel:
    """Common behaviour of the panels: layout, display, drawing into ``output``, error reporting."""

    widget: w.Widget
    output: w.Output
    status: w.HTML
    result = None
    error: str | None = None
    figure = None

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)

    def _connect(self, controls: Iterable[w.ValueWidget]) -> None:
        for control in controls:
            control.observe(lambda change: self.update(), names="value")

    def _assemble(self, *rows) -> None:
        """Lay the panel out: one line per row (a control, or a list of controls side by side), then the
        ``status`` line and the ``output`` area; every control of the rows triggers ``update()``."""
        self.status = w.HTML()
        self.output = w.Output()
        lines = [w.HBox(list(row)) if isinstance(row, (list, tuple)) else row for row in rows]
        self.widget = w.VBox([*lines, self.status, self.output])
        self._connect([c for row in rows for c in (row if isinstance(row, (list, tuple)) else [row])])

    def _show(self, fig) -> None:
        """Draw ``fig`` into the output area (and close it, so that it is not shown twice)."""
        from IPython import get_ipython
        from IPython.display import display

        self.figure = fig
        if get_ipython() is not None:  # outside IPython (tests) there is nowhere to draw
            with self.output:
                self.output.clear_output(wait=True)
                display(fig)
        plt.close(fig)

    def _fail(self, exc: Exception) -> None:
        self.error = f"{type(exc).__name__}: {exc}"
        self.status.value = f"<b style='color:#b00'>{escape(self.error)}</b>"


def solve_status(solution: Solution, warm_started: bool | None = None, details: str = "") -> str:
    """The HTML status line of a solve: its status (green on success, red otherwise), formulation,
    grid, iterations, whether it was warm started and its wall time; ``details`` (HTML) follows on a
    second line, and the solver's message on a third when the solve failed."""
    colour = "#070" if solution.success else "#b00"
    warm = ", warm start" if warm_started else ""
    line = (
        f"<span style='color:{colour}'><b>{escape(solution.status)}</b></span> "
        f"({solution.formulation}, {solution.nodes} nodes, {solution.stats.get('iterations')} iterations"
        f"{warm}, {solution.stats.get('wall_time_s', float('nan')):.2g} s)"
    )
    if details:
        line += f"<br>{details}"
    if not solution.success:
        line += f"<br>{escape(solution.message)}"
    return line


def constraint_usage(solution: Solution, verification: Verification) -> dict:
    """The fraction of its limit each path and design constraint group uses, re-simulated.

    For every group, the largest of value / upper bound (where the upper bound is finite and
    positive) and value / lower bound (where it is finite and negative), over the re-simulation's
    times for a path constraint: 1 means active, above 1 violated. Groups without such a bound are
    left out. The values come from the problem's own constraint functions, evaluated on
    ``verification.trajectory`` at ``verification.times`` with the solution's design.
    """
    problem = solution.problem
    params = problem.parameters(solution.design_vector)
    times = verification.times
    q, qd, qdd, u = verification.trajectory(times)
    response = Response(times, q, qd, qdd, u, params)
    groups = [(pc, np.atleast_2d(pc.fn(response))) for pc in problem.path_constraints]
    groups += [(dc, np.reshape(np.asarray(dc.fn(params), dtype=float), (-1, 1))) for dc in problem.design_constraints]
    usage = {}
    for group, values in groups:
        values = np.real(np.asarray(values, dtype=float))
        lower = np.broadcast_to(np.asarray(group.lower, dtype=float), (group.size,))[:, None]
        upper = np.broadcast_to(np.asarray(group.upper, dtype=float), (group.size,))[:, None]
        ratios = []
        with np.errstate(divide="ignore", invalid="ignore"):
            for bound, usable in ((upper, np.isfinite(upper) & (upper > 0)), (lower, np.isfinite(lower) & (lower < 0))):
                if np.any(usable):
                    ratios.append(np.max(np.where(usable, values / bound, -np.inf)))
        if ratios:
            usage[group.name] = float(max(ratios))
    return usage


def solve_from_last(
    problem: Problem,
    last_success: Solution | None,
    formulation: str,
    nodes: int,
    cold_guess,
    formulation_options: dict | None = None,
    options: dict | None = None,
    warm_options: dict | None = None,
) -> tuple[Solution, bool]:
    """Solve ``problem`` first from ``last_success`` stretched to the problem's horizon
    (:func:`dynopt_lite.guesses.time_scaled_guess`, with ``warm_options`` added to ``options``), then,
    if there is none or that solve fails, from ``cold_guess``.

    Parameters
    ----------
    problem : Problem
    last_success : Solution or None
        The previous successful optimum of a related problem (same model, any horizon).
    formulation, nodes, formulation_options
        Passed to :func:`dynopt_lite.solve`.
    cold_guess
        Any ``initial_guess=`` of :func:`dynopt_lite.solve`, used without a warm start.
    options, warm_options : dict, optional
        Solver options of every solve, and those added to the warm-started one only (e.g.
        ``{"ipopt.mu_init": WARM_START_MU_INIT}``).

    Returns
    -------
    (Solution, bool)
        The solution and whether it came from the warm start.
    """
    settings = {"formulation_options": dict(formulation_options or {})}
    options = dict(options or {})
    if last_success is not None:
        solution = solve(
            problem,
            formulation,
            nodes,
            initial_guess=time_scaled_guess(last_success, problem),
            **settings,
            **{**(warm_options or {}), **options},
        )
        if solution.success:
            return solution, True
    return solve(problem, formulation, nodes, initial_guess=cold_guess, **settings, **options), False


class WarmStart:
    """Warm-then-cold re-solves of related problems with one formulation, grid and options.

    Holds the last successful optimum (``last_success``); :meth:`solve` starts from it (see
    :func:`solve_from_last`) and remembers the new optimum when it succeeds. A panel that re-solves
    owns one; :meth:`remember` lets it seed the sequence with an optimum it was given.
    """

    def __init__(
        self,
        formulation: str,
        nodes: int,
        formulation_options: dict | None = None,
        options: dict | None = None,
        warm_options: dict | None = None,
    ):
        self.formulation, self.nodes = formulation, int(nodes)
        self.formulation_options = dict(formulation_options or {})
        self.options, self.warm_options = dict(options or {}), dict(warm_options or {})
        self.last_success: Solution | None = None

    def remember(self, solution: Solution) -> None:
        """Keep ``solution`` as the next warm start if it succeeded."""
        if solution.success:
            self.last_success = solution

    def solve(self, problem: Problem, cold_guess) -> tuple[Solution, bool]:
        """(solution, warm started) of ``problem``; see :func:`solve_from_last`."""
        solution, warm = solve_from_last(
            problem,
            self.last_success,
            self.formulation,
            self.nodes,
            cold_guess,
            self.formulation_options,
            self.options,
            self.warm_options,
        )
        self.remember(solution)
        return solution, warm


# -- progress of long loops -------------------------------------------------------------------------
class Progress:
    """A progress bar usable as a callback ``progress(done, total, label="")``.

    Attributes: ``bar`` (IntProgress), ``label`` (Label), ``widget`` (both in a box).
    """

    def __init__(self, description: str = "", display: bool = True):
        self.bar = w.IntProgress(value=0, min=0, max=1, description=description)
        self.label = w.Label()
        self.widget = w.HBox([self.bar, self.label])
        if display:
            from IPython.display import display as show

            show(self.widget)

    def __call__(self, done: int, total: int, label: str = "") -> None:
        if total < 0 or done < 0:
            raise ValueError(f"progress: done and total must be >= 0; got done = {done}, total = {total}")
        self.bar.max = max(int(total), 1)
        self.bar.value = min(int(done), self.bar.max)
        self.bar.bar_style = "success" if done >= total else ""
        self.label.value = f"{done}/{total}" + (f"  {label}" if label else "")

    def report(self, event) -> None:
        """The progress callback of :func:`dynopt_lite.compare.compare` (``progress=bar.report``): an
        event of :mod:`dynopt_lite.events` sets the bar to its ``done`` of ``total`` items and the
        label to its ``text``; anything else (a message) only changes the label."""
        if isinstance(event, Event):
            self(event.done, event.total, event.text)
        else:
            self.label.value = str(event)

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def progress_bar(description: str = "", display: bool = True) -> Progress:
    """A progress bar for long loops in notebooks; call it as ``progress(done, total, label)``.

    >>> progress = progress_bar("sweep")                      # doctest: +SKIP
    >>> for i, nodes in enumerate(grids):                      # doctest: +SKIP
    ...     solve(problem, "tr", nodes); progress(i + 1, len(grids), f"{nodes} nodes")
    """
    return Progress(description, display)


def track(items, description: str = "", display: bool = True):
    """Iterate over ``items`` while a progress bar counts them (label: the current item)."""
    items = list(items)
    progress = Progress(description, display)
    progress(0, len(items))
    for i, item in enumerate(items):
        yield item
        progress(i + 1, len(items), str(item))


def nice_step(lower: float, upper: float) -> float:
    """A round slider step giving at least about 200 positions between the bounds."""
    return 10.0 ** math.floor(math.log10((upper - lower) / 200))


def escape(text: str) -> str:
    """``text`` with the HTML special characters &, <, > escaped, for a status line."""
    return str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
