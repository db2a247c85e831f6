"""Panels about solving, lessons 08 and 12 (presentation only).

    scaling_panel()       lesson 08a: solver and scaling on/off -> iterations and optimum of each run,
                          collected side by side (scaling changes the path, not the optimum)
    formulation_panel()   lesson 12: formulation and grid -> the NLP's size, the effort, and the
                          accuracy of the optimum by re-simulation, collected in a work-precision picture

Both follow :mod:`dynopt_lite.widgets.base` and compute through :func:`dynopt_lite.solve` and
:meth:`Solution.verify` only. Tests drive them without a browser by setting ``.value``.
"""

from __future__ import annotations

from dataclasses import dataclass

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..api import solve
from ..examples.oscillator import isolator_problem
from ..examples.suspension import suspension_problem
from ..formulations import applicable_formulations
from ..problem import Problem
from ..results import Solution, Verification
from ..solvers import BACKEND_OF
from ..validation import check_choice
from .base import LABEL_STYLE, Panel, solve_status

__all__ = ["FormulationPanel", "FormulationRun", "ScalingPanel", "formulation_panel", "scaling_panel"]


# -- lesson 08a: scaling and solvers -------------------------------------------------------------------
class ScalingPanel(Panel):
    """A solver dropdown and a scaling toggle over one NLP; every run is kept and compared. Built by
    :func:`scaling_panel`."""

    def __init__(
        self,
        problem: Problem,
        formulation: str,
        nodes: int,
        solvers,
        solver: str,
        scaling: bool,
        initial_guess,
        options: dict,
    ):
        self.problem, self.formulation_name, self.nodes = problem, formulation, int(nodes)
        self.initial_guess, self.options = initial_guess, dict(options)
        self.solver = w.Dropdown(options=list(solvers), value=solver, description="solver", style=LABEL_STYLE)
        self.scaling = w.Checkbox(value=bool(scaling), description="scaling (scaling=True)", style=LABEL_STYLE)
        self.runs: dict[tuple[str, bool], Solution] = {}
        self._assemble([self.solver, self.scaling])
        self.update()

    def update(self) -> None:
        """Solve with the chosen solver and scaling (once per pair; a repeated pair is shown again)."""
        key = (self.solver.value, bool(self.scaling.value))
        try:
            if key not in self.runs:
                self.runs[key] = solve(
                    self.problem,
                    self.formulation_name,
                    self.nodes,
                    BACKEND_OF[key[0]],
                    key[0],
                    scaling=key[1],
                    initial_guess=self.initial_guess,
                    **self.options,
                )
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        solution = self.result = self.runs[key]
        self.error = None
        others = [s for k, s in self.runs.items() if k != key and s.success]
        agreement = ""
        if others and solution.success:
            spread = max(abs(s.cost / solution.cost - 1) for s in others)
            agreement = f"; largest relative difference from the other successful runs' costs {spread:.1e}"
        self.status.value = solve_status(
            solution, details=f"{'scaled' if key[1] else 'unscaled'}: cost <b>{solution.cost:.6g}</b>{agreement}"
        )
        labels = [f"{solver}\n{'scaled' if scaled else 'unscaled'}" for solver, scaled in self.runs]
        iterations = [s.stats.get("iterations") or 0 for s in self.runs.values()]
        colours = ["C0" if scaled else "C1" for _, scaled in self.runs]
        fig, (ax_i, ax_c) = plt.subplots(1, 2, figsize=(11, 3.4))
        ax_i.bar(labels, iterations, color=colours)
        ax_i.set_ylabel("iterations")
        ax_i.set_title("runs so far (blue: scaled, orange: unscaled)", fontsize=9)
        reference = (
            min(s.cost for s in self.runs.values() if s.success)
            if any(s.success for s in self.runs.values())
            else np.nan
        )
        ax_c.bar(labels, [abs(s.cost / reference - 1) + 1e-16 for s in self.runs.values()], color=colours)
        ax_c.set_yscale("log")
        ax_c.set_ylabel("cost / lowest cost - 1")
        for ax in (ax_i, ax_c):
            ax.tick_params(axis="x", labelsize=8)
        fig.tight_layout()
        self._show(fig)


def scaling_panel(
    problem: Problem | None = None,
    formulation: str = "cd",
    nodes: int = 61,
    solvers=("ipopt", "trust-constr"),
    solver: str = "ipopt",
    scaling: bool = True,
    initial_guess="simulation",
    **options,
) -> ScalingPanel:
    """One NLP, several solvers, scaling on or off: each change solves (once per solver and scaling)
    with :func:`dynopt_lite.solve` and adds the run to two bar charts, iterations and the cost's
    distance from the lowest cost found, so that what scaling changes (the iterations) and what it
    does not (the optimum) can be read side by side.

    Parameters
    ----------
    problem : Problem, optional
        Default: the suspension over its first second
        (:func:`~dynopt_lite.examples.suspension.suspension_problem` with ``horizon=1.0``).
    formulation, nodes : str, int
        The formulation and grid of every run.
    solvers : sequence of str
        The dropdown's solvers; each runs on its own backend (``dynopt_lite.solvers.BACKEND_OF``, from the registry).
    solver, scaling : str, bool
        The first run.
    initial_guess, **options
        Passed to :func:`dynopt_lite.solve` for every run.

    Returns
    -------
    ScalingPanel
        ``result`` is the last Solution; ``runs`` maps (solver, scaling) to its Solution.
    """
    solvers = list(solvers)
    for name in solvers:
        check_choice("solvers", name, list(BACKEND_OF))
    check_choice("solver", solver, solvers)
    if not isinstance(scaling, bool):
        raise TypeError(f"scaling_panel: scaling must be a bool; got {type(scaling).__name__}")
    problem = suspension_problem(horizon=1.0) if problem is None else problem
    return ScalingPanel(problem, formulation, nodes, solvers, solver, scaling, initial_guess, options)


# -- lesson 12: choosing a formulation -----------------------------------------------------------------
@dataclass
class FormulationRun:
    """One solve of :class:`FormulationPanel` with its re-simulation.

    Attributes
    ----------
    solution : Solution
    verification : Verification
    peak_error : float or None
        |true peak / cost - 1| of a min-max cost, from the re-simulation (None without a peak cost).
    worst : tuple (str, float) or None
        The most violated constraint group between the grid points and its violation (SI).
    """

    solution: Solution
    verification: Verification
    peak_error: float | None
    worst: tuple | None


class FormulationPanel(Panel):
    """Formulation and grid dropdowns over one problem; keeps every run in a work-precision picture.
    Built by :func:`formulation_panel`."""

    def __init__(self, problem: Problem, formulations, formulation: str, nodes: int, node_choices, options: dict):
        self.problem, self.options = problem, dict(options)
        self.formulation = w.Dropdown(
            options=list(formulations), value=formulation, description="formulation", style=LABEL_STYLE
        )
        self.nodes = w.Dropdown(
            options=sorted(set(node_choices) | {int(nodes)}),
            value=int(nodes),
            description="nodes N + 1",
            style=LABEL_STYLE,
        )
        self.runs: dict[tuple[str, int], FormulationRun] = {}
        self._assemble([self.formulation, self.nodes])
        self.update()

    def _run(self, formulation: str, nodes: int) -> FormulationRun:
        solution = solve(self.problem, formulation, nodes, **self.options)
        check = solution.verify()
        peak_error = None if check.peak is None or not solution.cost else abs(check.peak / solution.cost - 1)
        worst = check.worst(1)
        return FormulationRun(solution, check, peak_error, worst[0] if worst else None)

    def update(self) -> None:
        """Solve with the chosen formulation and grid (once per pair), verify, redraw."""
        key = (self.formulation.value, int(self.nodes.value))
        try:
            if key not in self.runs:
                self.runs[key] = self._run(*key)
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        run = self.result = self.runs[key]
        self.error = None
        solution, stats = run.solution, run.solution.stats
        peak = "" if run.peak_error is None else f"; re-simulated peak off the cost by <b>{run.peak_error:.2%}</b>"
        worst = (
            "; no constraint violated between the grid points"
            if run.worst is None
            else f"; worst violation between the grid points: {run.worst[0]} by {run.worst[1]:.2g}"
        )
        self.status.value = solve_status(
            solution,
            details=(
                f"{stats.get('n_variables')} variables, {stats.get('n_equality')} equalities, "
                f"{stats.get('n_inequality')} inequalities, {stats.get('jac_nnz')} Jacobian nonzeros; "
                f"cost <b>{solution.cost:.6g}</b>{peak}{worst}"
            ),
        )
        fig, (ax_w, ax_s) = plt.subplots(1, 2, figsize=(11, 3.8))
        for index, name in enumerate(self.formulation.options):
            runs = sorted(((n, r) for (f, n), r in self.runs.items() if f == name), key=lambda item: item[0])
            if not runs:
                continue
            times = [r.solution.stats.get("wall_time_s", np.nan) for _, r in runs]
            errors = [max(r.peak_error or 0.0, 1e-8) for _, r in runs]
            ax_w.loglog(times, errors, "o-", color=f"C{index}", label=name)
            ax_s.plot(
                [n for n, _ in runs],
                [r.solution.stats.get("n_variables") for _, r in runs],
                "o-",
                color=f"C{index}",
                label=name,
            )
            for (n, _), t, e in zip(runs, times, errors):
                ax_w.annotate(str(n), (t, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
        current = (solution.stats.get("wall_time_s", np.nan), max(run.peak_error or 0.0, 1e-8))
        ax_w.plot(*current, "o", mfc="none", mec="k", ms=12)
        ax_w.set_xlabel("solve time (s)")
        ax_w.set_ylabel("|re-simulated peak / cost - 1|")
        ax_w.set_title("work and precision of the runs so far (labels: nodes)", fontsize=9)
        ax_w.legend(fontsize="small")
        ax_s.set_xlabel("nodes N + 1")
        ax_s.set_ylabel("NLP variables")
        ax_s.legend(fontsize="small")
        fig.tight_layout()
        self._show(fig)


def formulation_panel(
    problem: Problem | None = None,
    formulations=None,
    formulation: str = "tr",
    nodes: int = 51,
    node_choices=(26, 51, 101, 201),
    **options,
) -> FormulationPanel:
    """Choosing a formulation: each choice of formulation and grid solves once with
    :func:`dynopt_lite.solve`, re-simulates the optimum with :meth:`Solution.verify` and adds the run to
    a work-precision picture (solve time against the re-simulated error of the peak) and to the
    NLP's size against the grid.

    Parameters
    ----------
    problem : Problem, optional
        A problem with a min-max cost (default: the isolator,
        :func:`~dynopt_lite.examples.oscillator.isolator_problem`).
    formulations : sequence of str, optional
        The dropdown's choices (default: every formulation that applies to the problem).
    formulation, nodes : str, int
        The first run.
    node_choices : sequence of int
        The grid dropdown's choices.
    **options
        Passed to :func:`dynopt_lite.solve` (backend, solver, solver options).

    Returns
    -------
    FormulationPanel
        ``result`` is the last :class:`FormulationRun`; ``runs`` maps (formulation, nodes) to each.
    """
    problem = isolator_problem() if problem is None else problem
    allowed = applicable_formulations(problem)
    formulations = allowed if formulations is None else list(formulations)
    for name in formulations:
        check_choice("formulations", name, allowed)
    check_choice("formulation", formulation, formulations)
    return FormulationPanel(problem, formulations, formulation, nodes, node_choices, options)
