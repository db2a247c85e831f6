"""Panels where the methods are taught, lessons 02 to 07 (presentation only).

    fd_step_panel()          lesson 02: the relative step of central differences against the error of
                             the gradients (truncation at large steps, round-off at small ones)
    transcription_panel()    lessons 04 and 06: formulation and nodes -> the labelled Jacobian sparsity
                             picture and the error of the simulation against the closed form
    stability_panel()        lesson 07: omega h -> every formulation's amplification per step and a
                             free-vibration response

Each follows :mod:`dynopt_lite.widgets.base` (controls with ``continuous_update=False``, ``status``,
``output``, ``widget``, ``result``, ``update()``) and computes through the library only:
:func:`~dynopt_lite.formulations.conventional.design_gradients`,
:func:`~dynopt_lite.formulations.jacobian_structure`, :func:`dynopt_lite.simulate_formulation`,
:func:`~dynopt_lite.models.oscillator_exact` and :func:`~dynopt_lite.stability.amplification`.
Tests drive them without a browser by setting ``.value``.
"""

from __future__ import annotations

from dataclasses import dataclass

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..api import simulate_formulation
from ..examples.oscillator import isolator_problem, simulation_problem
from ..formulations import formulations_with, jacobian_structure
from ..formulations.conventional import design_gradients
from ..models.oscillator import Oscillator, oscillator_exact
from ..plotting import plot_sparsity
from ..problem import Problem
from ..results import Solution
from ..stability import amplification
from ..validation import check_choice
from .base import LABEL_STYLE, Panel, release_slider

__all__ = [
    "FiniteDifferenceError",
    "FiniteDifferencePanel",
    "StabilityPanel",
    "StabilityView",
    "TranscriptionPanel",
    "TranscriptionView",
    "fd_step_panel",
    "stability_panel",
    "transcription_panel",
]

#: relative steps of central differences that :func:`fd_step_panel` evaluates at construction
FD_SWEEP = tuple(10.0 ** np.arange(-13.0, 0.0, 3.0))


def _stacked(gradients) -> np.ndarray:
    """All gradients of a :class:`DesignGradients` as one (m, n_z) matrix: the cost's row first."""
    return np.vstack([gradients.cost_gradient, gradients.constraint_jacobian])


# -- lesson 02: the step of finite differences -------------------------------------------------------
@dataclass
class FiniteDifferenceError:
    """Central differences at one relative step against direct differentiation.

    Attributes
    ----------
    step : float
        Relative step delta of the central differences (dimensionless).
    error : float
        Norm-wise relative difference of all m gradients from the direct method's.
    simulations : int
        Newmark integrations the differences took (1 + 2 n_b: the peak variable beta needs no simulation).
    """

    step: float
    error: float
    simulations: int


class FiniteDifferencePanel(Panel):
    """A log slider for the relative step of central differences; shows the gradient error against the
    step. Built by :func:`fd_step_panel`."""

    def __init__(self, problem: Problem, design, nodes: int, step: float, step_range: tuple, sweep):
        self.problem, self.design, self.nodes = problem, design, int(nodes)
        self.reference = design_gradients(problem, design, nodes=self.nodes, method="direct")
        self.curve: dict[float, float] = {}
        for value in sweep:
            self.curve[float(value)] = self._evaluate(float(value)).error
        self.step = release_slider(
            w.FloatLogSlider,
            step,
            (step_range[0], step_range[1], 0.25),
            "relative step δ",
            base=10,
            readout_format=".1e",
        )
        self._assemble(self.step)
        self.update()

    def _evaluate(self, step: float) -> FiniteDifferenceError:
        fd = design_gradients(self.problem, self.design, nodes=self.nodes, method="fd", fd_step=step)
        reference = _stacked(self.reference)
        error = float(np.linalg.norm(_stacked(fd) - reference) / np.linalg.norm(reference))
        return FiniteDifferenceError(step, error, fd.simulations)

    def update(self) -> None:
        """Difference the gradients at the slider's step, compare with the direct method, redraw."""
        try:
            result = self._evaluate(float(self.step.value))
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        self.result, self.error = result, None
        self.curve[result.step] = result.error
        best = min(self.curve, key=self.curve.get)
        regime = (
            "round-off dominates: a larger step helps"
            if result.step < best
            else "truncation dominates: a smaller step helps"
            if result.step > best
            else "the best step found so far"
        )
        self.status.value = (
            f"δ = {result.step:.1e}: relative error of the {_stacked(self.reference).shape[0]} "
            f"gradients <b>{result.error:.2e}</b> ({result.simulations} simulations, against 1 "
            f"for the direct method); {regime}"
        )
        steps = np.array(sorted(self.curve))
        errors = np.array([self.curve[s] for s in steps])
        fig, ax = plt.subplots(figsize=(7, 3.8))
        ax.loglog(steps, errors, "o-", color="C0", ms=4, label="central differences vs direct")
        ax.loglog(steps, errors[-1] * (steps / steps[-1]) ** 2, "k:", lw=0.8, label="∝ δ² (truncation)")
        ax.loglog(steps, errors[0] * steps[0] / steps, "k--", lw=0.8, label="∝ 1/δ (round-off)")
        ax.loglog([result.step], [result.error], "o", color="C3", ms=9, label="slider")
        ax.set_ylim(0.3 * errors.min(), 3 * errors.max())
        ax.set_xlabel("relative step δ")
        ax.set_ylabel("relative gradient error")
        ax.legend(fontsize="small", loc="upper center")
        fig.tight_layout()
        self._show(fig)


def fd_step_panel(
    problem: Problem | None = None,
    design=None,
    nodes: int = 101,
    step: float = 1e-6,
    step_range: tuple = (-13, -1),
    sweep=FD_SWEEP,
) -> FiniteDifferencePanel:
    """The error of central-difference design gradients against their relative step.

    Each release differences all gradients of the conventional formulation at the slider's step
    (:func:`~dynopt_lite.formulations.conventional.design_gradients` with ``method="fd"``) and
    compares them with direct differentiation (``method="direct"``), exact for the discrete
    response. The picture keeps every step tried, on top of a sweep computed at construction.

    Parameters
    ----------
    problem : Problem, optional
        Default: :func:`~dynopt_lite.examples.oscillator.isolator_problem`.
    design : array, optional
        Default: the problem's starting design.
    nodes : int
        Grid points of the Newmark integration.
    step : float
        Starting relative step.
    step_range : (min, max)
        Slider range as powers of ten.
    sweep : sequence of float
        Steps evaluated at construction (empty for none).

    Returns
    -------
    FiniteDifferencePanel
        ``result`` is a :class:`FiniteDifferenceError`; ``curve`` maps every step tried to its error.
    """
    return FiniteDifferencePanel(
        isolator_problem() if problem is None else problem, design, nodes, step, step_range, sweep
    )


# -- lessons 04 and 06: what a formulation builds, and how accurate it is -------------------------
@dataclass
class TranscriptionView:
    """One formulation on one grid, as :class:`TranscriptionPanel` shows it.

    Attributes
    ----------
    formulation : str
    nodes : int
        Grid points N + 1.
    pattern : sparse matrix
        Nonzero pattern of the NLP's constraint Jacobian (constraints x variables).
    nonzeros : int
        Its structural nonzeros.
    blocks : (row_groups, column_blocks)
        Labelled (name, start, stop) groups of rows and columns.
    simulation : Solution
        The simulation by the formulation (:func:`dynopt_lite.simulate_formulation`).
    max_error : float
        max over the grid points of |q - q_exact|, m.
    """

    formulation: str
    nodes: int
    pattern: object
    nonzeros: int
    blocks: tuple
    simulation: Solution
    max_error: float


class TranscriptionPanel(Panel):
    """Formulation and nodes controls; redraws the labelled Jacobian sparsity picture and the error
    against the closed form. Built by :func:`transcription_panel`."""

    def __init__(self, problem: Problem, formulations, formulation: str, nodes: int, nodes_range: tuple):
        self.problem = problem
        state = problem.initial_state
        self._initial = (float(state[0][0]), float(state[1][0]))
        self.formulation = w.Dropdown(
            options=list(formulations), value=formulation, description="formulation", style=LABEL_STYLE
        )
        self.nodes = release_slider(w.IntSlider, nodes, nodes_range, "nodes N + 1")
        self.history: dict[str, dict[int, float]] = {}
        self._assemble([self.formulation, self.nodes])
        self.update()

    def _evaluate(self, formulation: str, nodes: int) -> TranscriptionView:
        pattern, blocks = jacobian_structure(self.problem, formulation, nodes)
        simulation = simulate_formulation(self.problem, formulation, nodes)
        if not simulation.success:
            raise ValueError(f"the {formulation} simulation on {nodes} nodes failed: {simulation.message}")
        exact, _, _ = oscillator_exact(simulation.t, *self._initial, **self.problem.model.parameters)
        error = float(np.max(np.abs(simulation.q[0] - exact)))
        return TranscriptionView(formulation, nodes, pattern, int(pattern.nnz), blocks, simulation, error)

    def update(self) -> None:
        """Build the Jacobian pattern, simulate, compare with the closed form, redraw."""
        try:
            result = self._evaluate(self.formulation.value, int(self.nodes.value))
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        self.result, self.error = result, None
        self.history.setdefault(result.formulation, {})[result.nodes] = result.max_error
        rows, cols = result.pattern.shape
        self.status.value = (
            f"{result.formulation}, {result.nodes} nodes: Jacobian {rows} x {cols} with "
            f"<b>{result.nonzeros}</b> nonzeros (density {result.nonzeros / (rows * cols):.1%}); "
            f"max |q - q_exact| at the nodes <b>{result.max_error:.2e}</b> m"
        )
        fig = plt.figure(figsize=(13, 4.4), constrained_layout=True)
        ax_j, ax_e, ax_h = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.2, 1, 1]})
        plot_sparsity(result.pattern, result.blocks, ax=ax_j, title=f"{result.formulation}: {result.nonzeros} nonzeros")
        simulation = result.simulation
        t_fine = np.linspace(0.0, self.problem.horizon, 801)
        exact_fine, _, _ = oscillator_exact(t_fine, *self._initial, **self.problem.model.parameters)
        exact_nodes, _, _ = oscillator_exact(simulation.t, *self._initial, **self.problem.model.parameters)
        ax_e.plot(t_fine, exact_fine, "k", lw=1, label="closed form")
        ax_e.plot(simulation.t, simulation.q[0], "o-", ms=3, lw=0.8, color="C1", label=f"{result.formulation} nodes")
        ax_e.plot(simulation.t, simulation.q[0] - exact_nodes, ".:", color="C3", ms=3, label="error")
        ax_e.set_xlabel("t (s)")
        ax_e.set_ylabel("q (m)")
        ax_e.legend(fontsize="small", loc="upper right")
        for name, errors in self.history.items():
            nodes = np.array(sorted(errors))
            ax_h.loglog(self.problem.horizon / (nodes - 1), [errors[n] for n in nodes], "o-", ms=4, label=name)
        ax_h.set_xlabel("h (s)")
        ax_h.set_ylabel("max error at the nodes (m)")
        ax_h.set_title("grids tried so far", fontsize=9)
        ax_h.legend(fontsize="small")
        self._show(fig)


def transcription_panel(
    formulations=("tr", "hs"),
    formulation: str | None = None,
    nodes: int = 11,
    nodes_range: tuple = (5, 61, 2),
    problem: Problem | None = None,
) -> TranscriptionPanel:
    """What a simultaneous formulation builds and how accurate it is, as the grid changes.

    Each change draws the labelled constraint Jacobian of the formulation on that grid
    (:func:`~dynopt_lite.formulations.jacobian_structure`, :func:`~dynopt_lite.plotting.plot_sparsity`),
    simulates with it (:func:`dynopt_lite.simulate_formulation`) and plots the error against the
    closed form (:func:`~dynopt_lite.models.oscillator_exact`); a log-log plot collects the maximum
    error of every grid tried, per formulation, so the order shows as a slope.

    Parameters
    ----------
    formulations : sequence of str
        The dropdown's simultaneous formulations (lesson 04: TR and HS; lesson 06: the second-order ones).
    formulation : str, optional
        Starting formulation (default: the first).
    nodes, nodes_range : int, (min, max, step)
        Starting grid points N + 1 and the slider's range.
    problem : Problem, optional
        An unforced-or-harmonically-forced oscillator response without design (default:
        :func:`~dynopt_lite.examples.oscillator.simulation_problem`).

    Returns
    -------
    TranscriptionPanel
        ``result`` is a :class:`TranscriptionView`; ``history`` maps formulation -> nodes -> max error.
    """
    formulations = list(formulations)
    for name in formulations:
        check_choice("formulations", name, formulations_with("simultaneous"))
    formulation = formulations[0] if formulation is None else formulation
    check_choice("formulation", formulation, formulations)
    problem = simulation_problem() if problem is None else problem
    if not isinstance(problem.model, Oscillator) or problem.design:
        raise ValueError(
            "transcription_panel: problem must be an oscillator response without design variables "
            "(its closed form is the reference), e.g. examples.oscillator.simulation_problem()"
        )
    return TranscriptionPanel(problem, formulations, formulation, int(nodes), nodes_range)


# -- lesson 07: stability against omega h -------------------------------------------------------------
@dataclass
class StabilityView:
    """Every formulation at one omega h, as :class:`StabilityPanel` shows it.

    Attributes
    ----------
    omega_h : float
        Natural frequency times step (dimensionless).
    amplification : dict
        Formulation -> spectral radius of its one-step map (at most one: stable).
    responses : dict
        Formulation -> free-vibration simulation (q(0) = 1 m, qd(0) = 0, omega = 1 rad/s, h = omega_h s).
    """

    omega_h: float
    amplification: dict
    responses: dict

    @property
    def unstable(self) -> list[str]:
        """The formulations whose amplification exceeds one at this omega h."""
        return [name for name, rho in self.amplification.items() if rho > 1.0 + 1e-9]


class StabilityPanel(Panel):
    """An omega h slider; shows each formulation's amplification per step and a free-vibration response.
    Built by :func:`stability_panel`."""

    def __init__(self, formulations, omega_h: float, omega_h_range: tuple, periods: float):
        self.formulations, self.periods = list(formulations), float(periods)
        self.omega_h = release_slider(w.FloatSlider, omega_h, omega_h_range, "ω h", readout_format=".2f")
        self.history: dict[str, dict[float, float]] = {name: {} for name in self.formulations}
        self._assemble(self.omega_h)
        self.update()

    def _evaluate(self, omega_h: float) -> StabilityView:
        rho = {name: amplification(name, omega_h) for name in self.formulations}
        steps = int(np.ceil(self.periods * 2 * np.pi / omega_h))
        free = Problem(
            Oscillator(damping=0.0, force_amplitude=0.0, stiffness=1.0),
            steps * omega_h,
            initial_state=([1.0], [0.0]),
            name="free_vibration",
        )
        responses = {name: simulate_formulation(free, name, steps + 1) for name in self.formulations}
        return StabilityView(omega_h, rho, responses)

    def update(self) -> None:
        """Measure every formulation's amplification at the slider's omega h, simulate, redraw."""
        try:
            result = self._evaluate(float(self.omega_h.value))
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        self.result, self.error = result, None
        for name, rho in result.amplification.items():
            self.history[name][result.omega_h] = rho
        unstable = result.unstable
        verdict = (
            "<span style='color:#070'>every formulation is stable</span>"
            if not unstable
            else "<span style='color:#b00'>unstable: "
            + ", ".join(f"{name} (ρ = {result.amplification[name]:.3g})" for name in unstable)
            + "</span>"
        )
        self.status.value = f"ω h = {result.omega_h:.2f}: {verdict}"
        fig, (ax_r, ax_q, ax_h) = plt.subplots(1, 3, figsize=(13, 3.8), gridspec_kw={"width_ratios": [0.8, 1.3, 1]})
        names = list(result.amplification)
        values = [result.amplification[name] for name in names]
        ax_r.bar(names, values, color=["C3" if name in unstable else "C0" for name in names])
        ax_r.axhline(1.0, color="k", lw=0.8)
        ax_r.set_ylabel("amplification per step ρ")
        ax_r.set_ylim(0.0, max(1.5, 1.1 * max(values)))
        ax_r.tick_params(axis="x", labelrotation=45)
        t_fine = np.linspace(0.0, next(iter(result.responses.values())).problem.horizon, 600)
        ax_q.plot(t_fine, np.cos(t_fine), "k", lw=1, label="exact")
        for index, (name, response) in enumerate(result.responses.items()):
            ax_q.plot(response.t, response.q[0], ".-", color=f"C{index}", ms=3, lw=0.7, label=name)
        ax_q.set_ylim(-2.5, 2.5)
        ax_q.set_xlabel("t (s), ω = 1 rad/s")
        ax_q.set_ylabel("q (m)")
        ax_q.legend(fontsize="x-small", ncol=2, loc="lower left")
        for index, (name, points) in enumerate(self.history.items()):
            x = np.array(sorted(points))
            ax_h.plot(x, [points[v] for v in x], "o-", color=f"C{index}", ms=3, label=name)
        ax_h.axvline(2.0, color="C2", ls=":", lw=1)
        ax_h.text(2.0, 1.0, " CD: ω h < 2", color="C2", fontsize=8, rotation=90, va="bottom")
        ax_h.axvline(result.omega_h, color="0.5", lw=0.8)
        ax_h.axhline(1.0, color="k", lw=0.8)
        ax_h.set_ylim(0.9, max(1.5, 1.1 * max(max(p.values()) for p in self.history.values())))
        ax_h.set_xlabel("ω h")
        ax_h.set_ylabel("ρ (values tried so far)")
        fig.tight_layout()
        self._show(fig)


def stability_panel(
    formulations=None, omega_h: float = 1.0, omega_h_range: tuple = (0.1, 4.0, 0.05), periods: float = 3.0
) -> StabilityPanel:
    """Every formulation's stability against the step: an omega h slider.

    Each release measures the amplification per step of each formulation's one-step map on the
    undamped oscillator (:func:`~dynopt_lite.stability.amplification`, from the formulations' own
    simulations) and simulates a free vibration over about ``periods`` periods with that step.
    A third plot collects every omega h tried; the explicit CD formulation's limit omega h = 2 is
    marked.

    Parameters
    ----------
    formulations : sequence of str
        Simultaneous formulations to compare (default: all six, the formulations with the
        ``simultaneous`` capability).
    omega_h, omega_h_range : float, (min, max, step)
        Starting value and slider range (dimensionless).
    periods : float
        Length of the free vibration in periods of the exact motion.

    Returns
    -------
    StabilityPanel
        ``result`` is a :class:`StabilityView`; ``history`` maps formulation -> omega h -> rho.
    """
    formulations = list(formulations_with("simultaneous") if formulations is None else formulations)
    for name in formulations:
        check_choice("formulations", name, formulations_with("simultaneous"))
    low, high, _ = omega_h_range
    if not 0.0 < low <= omega_h <= high:
        raise ValueError(f"stability_panel: omega_h {omega_h!r} must lie in the slider range [{low}, {high}], low > 0")
    return StabilityPanel(formulations, float(omega_h), omega_h_range, periods)
