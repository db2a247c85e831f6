"""A panel for lesson 14: refine a solution's grid to a tolerance set by a slider (presentation only).

    refinement_panel(start)   a logarithmic tolerance slider; each release calls
                              :func:`dynopt_lite.refine` on the starting Solution and draws the
                              response of the refined optimum with the grid's density (points per
                              second, 1 / h_k) and the error estimate per interval over it.

The panel follows :mod:`dynopt_lite.widgets.base`: the slider ``tolerance`` (``continuous_update=False``),
``status``, ``output``, ``widget``, ``result`` (the refined Solution, with its ``refinement``) and
``update()``. Tests set ``.value`` without a browser.
"""

from __future__ import annotations

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..problem import Response
from ..refine import path_violation, refine
from ..results import Solution
from .base import Panel, release_slider, solve_status

__all__ = ["RefinementPanel", "refinement_panel", "response_of"]


def response_of(solution: Solution, times: np.ndarray) -> np.ndarray:
    """The response the cost measures, along the solution's interpolant at ``times`` (s): the peak
    cost's response (its first row) when the cost has one, otherwise the first coordinate q_1."""
    p = solution.problem.parameters(solution.design_vector)
    values = [np.real(np.asarray(v)) if v is not None else None for v in solution.interpolant(times)]
    peak = solution.problem.cost.peak if solution.problem.cost is not None else None
    if peak is None:
        return values[0][0]
    return np.atleast_2d(np.real(np.asarray(peak(Response(times, *values, p)))))[0]


class RefinementPanel(Panel):
    """Tolerance -> the refined grid, its density and error estimate over the optimal response."""

    def __init__(self, start: Solution, tolerance: float = 3e-3, tolerances=(1e-4, 1e-1), max_rounds: int = 4):
        if not isinstance(start, Solution):
            raise TypeError(f"refinement_panel: start must be a dynopt_lite Solution; got {type(start).__name__}")
        self.start, self.max_rounds = start, max_rounds
        low, high = (float(np.log10(value)) for value in tolerances)
        self.tolerance = release_slider(
            w.FloatLogSlider, tolerance, (low, high, 0.25), "tolerance (relative local error)", base=10
        )
        self._assemble(self.tolerance)
        self.update()

    def update(self) -> None:
        """Refine the starting solution to the slider's tolerance and redraw."""
        try:
            solution = refine(self.start, self.tolerance.value, max_rounds=self.max_rounds)
            estimate = np.maximum(solution.error_estimate().per_interval, path_violation(solution))
        except Exception as exc:  # show the message in the panel
            self._fail(exc)
            return
        self.result, self.error = solution, None
        rounds = solution.refinement.rounds
        self.status.value = solve_status(
            solution,
            details=(
                f"refinement <b>{solution.refinement.status}</b>: nodes per round "
                f"{' → '.join(str(r.nodes) for r in rounds)}; cost {solution.cost:.6g}; "
                f"largest estimate {rounds[-1].max_estimate:.2g} (tolerance {self.tolerance.value:.2g}); "
                f"all rounds {solution.refinement.total_time_s:.2g} s"
            ),
        )
        t = np.asarray(solution.t)
        fine = np.linspace(t[0], t[-1], 2000)
        fig, ax = plt.subplots(figsize=(10, 3.6))
        ax.plot(fine, response_of(solution, fine), color="0.3", lw=1)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("response the cost measures", color="0.3")
        right = ax.twinx()
        right.stairs(1.0 / np.diff(t), t, baseline=None, color="C0", lw=1.4, label="grid density 1/h_k (1/s)")
        right.stairs(
            np.maximum(estimate, np.finfo(float).tiny) / self.tolerance.value,
            t,
            baseline=None,
            color="C3",
            lw=1.0,
            label="estimate / tolerance",
        )
        right.axhline(1.0, color="C3", ls=":", lw=0.8)
        right.set_yscale("log")
        right.legend(loc="upper right", fontsize="small")
        ax.set_title(f"{solution.formulation}: {solution.nodes} nodes", fontsize=10)
        fig.tight_layout()
        self._show(fig)


def refinement_panel(start: Solution, tolerance: float = 3e-3, **options) -> RefinementPanel:
    """The panel of lesson 14 (see the module docstring); ``options``: ``tolerances`` (the slider's
    range) and ``max_rounds``."""
    return RefinementPanel(start, tolerance, **options)
