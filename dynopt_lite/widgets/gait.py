"""A panel for the walking step of lesson 11: speed and step length sliders that re-solve (presentation only).

    gait_step_panel()      sliders V (m/s) and S (m) -> the periodic step re-solved with
                           :func:`dynopt_lite.solve`, warm started from the previous optimum,
                           re-simulated (:func:`~dynopt_lite.examples.gait.resimulation_check`) and
                           checked for admissibility (:func:`~dynopt_lite.examples.gait.admissibility`)

The panel follows :mod:`dynopt_lite.widgets.base`: it holds its widgets as attributes (``speed``,
``step_length``; ``continuous_update=False``), ``output``, ``status``, ``widget``, ``result`` (the last
Solution), ``resimulation`` and ``admissibility`` (the dicts of the two checks), ``warm_started``,
``warm`` (the :class:`~dynopt_lite.widgets.base.WarmStart` holding the formulation, grid, options and
last optimum) and ``update()``, the callback both sliders trigger. Tests drive it without a browser by
setting ``.value``.

Why not :class:`dynopt_lite.resolve.Resolver`: a new speed changes the horizon T = S / V, hence the
grid spacing baked into every collocation defect, and the step length is a number inside the
``landing`` boundary condition, not a model parameter; so each move builds the NLP afresh and only the
starting point is reused.
"""

from __future__ import annotations

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..api import WARM_START_MU_INIT
from ..examples.gait import SPEED, STEP_LENGTH, admissibility, initial_guess, resimulation_check, step_problem
from ..results import Solution
from .base import Panel, WarmStart, release_slider, solve_status

__all__ = ["GaitStepPanel", "gait_step_panel", "step_of"]


def step_of(solution: Solution) -> tuple[float, float]:
    """(step length S in m, speed V in m/s) of a step optimum: S is where its swing foot lands (the
    ``landing`` condition holds to the solver's tolerance, so S is rounded to 1e-6 m)."""
    model = solution.problem.model
    step_length = round(float(np.asarray(model.swing_foot_position(solution.q[:, -1:]))[0, 0]), 6)
    return step_length, round(step_length / solution.problem.horizon, 6)


class GaitStepPanel(Panel):
    """Re-solve the periodic step when the speed or the step length changes. Built by
    :func:`gait_step_panel`."""

    def __init__(
        self,
        start: Solution | None,
        speed: float,
        step_length: float,
        speed_range: tuple,
        step_length_range: tuple,
        formulation: str,
        nodes: int,
        formulation_options: dict | None,
        verify: bool,
        options: dict,
    ):
        self.warm = WarmStart(
            formulation, nodes, formulation_options, options, warm_options={"ipopt.mu_init": WARM_START_MU_INIT}
        )
        self.verify = bool(verify)
        self.speed = release_slider(w.FloatSlider, speed, speed_range, "speed V (m/s)", readout_format=".2f")
        self.step_length = release_slider(
            w.FloatSlider, step_length, step_length_range, "step length S (m)", readout_format=".2f"
        )
        self.resimulation: dict | None = None
        self.admissibility: dict | None = None
        self.warm_started = False
        self._assemble([self.speed, self.step_length])
        if start is not None:
            self.warm.remember(start)  # the first warm start
        if start is not None and step_of(start) == (step_length, speed):
            self._accept(start, warm_started=False)  # show the given optimum without solving again
        else:
            self.update()

    def update(self) -> None:
        """Solve the step of the slider values (warm start: the last successful optimum stretched to
        the new step time, with a small initial barrier; a cold start from
        :func:`~dynopt_lite.examples.gait.initial_guess` if that fails), check it, redraw."""
        try:
            problem = step_problem(self.step_length.value, self.speed.value)
            self._accept(*self.warm.solve(problem, initial_guess(problem)))
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)

    def _accept(self, solution: Solution, warm_started: bool) -> None:
        self.resimulation = resimulation_check(solution) if self.verify else None
        self.admissibility = admissibility(solution)
        self.result, self.warm_started, self.error = solution, warm_started, None
        self._draw(solution)

    def _draw(self, solution: Solution) -> None:
        model = solution.problem.model
        step_length, speed = step_of(solution)
        report = self.admissibility
        failed = [name for name, ok in report["checks"].items() if not ok]
        admissible = (
            "<span style='color:#070'>admissible</span>"
            if report["admissible"]
            else "<span style='color:#b00'>not admissible: " + ", ".join(failed) + "</span>"
        )
        landing = (
            ""
            if self.resimulation is None
            else f"; re-simulated landing {100 * self.resimulation['landing_distance']:.2g} cm from (S, 0)"
        )
        self.status.value = solve_status(
            solution,
            self.warm_started,
            f"S = {step_length:.2f} m, V = {speed:.2f} m/s, T = {solution.problem.horizon:.3g} s: "
            f"cost <b>{solution.cost:.5g}</b> N² m² s{landing}; {admissible}",
        )
        fig, (ax_s, ax_j) = plt.subplots(1, 2, figsize=(10, 3.6), gridspec_kw={"width_ratios": [1.3, 1]})
        points = model.joint_positions(solution.q)
        chains = (("stance_foot", "stance_knee", "hip", "trunk_top"), ("hip", "swing_knee", "swing_foot"))
        for k in np.linspace(0, solution.nodes - 1, 7).round().astype(int):
            for chain, shade in zip(chains, ("C0", "C1")):
                ax_s.plot(
                    [points[name][0, k] for name in chain],
                    [points[name][1, k] for name in chain],
                    "-o",
                    color=shade,
                    ms=2,
                    lw=1.2,
                    alpha=0.35 + 0.65 * k / (solution.nodes - 1),
                )
        ax_s.plot(points["swing_foot"][0], points["swing_foot"][1], ":", color="C1", lw=1, label="swing foot")
        ax_s.axhline(0.0, color="0.4", lw=1)
        ax_s.set_aspect("equal")
        ax_s.set_xlabel("x (m)")
        ax_s.set_ylabel("y (m)")
        ax_s.legend(loc="upper left", fontsize="small")
        phi = np.degrees(np.asarray(model.joint_angles(solution.q)))
        for row, name in enumerate(model.joint_angle_names):
            ax_j.plot(solution.t, phi[row], label=name.replace("_", " "))
        ax_j.set_xlabel("t (s)")
        ax_j.set_ylabel("joint angle (°)")
        ax_j.legend(fontsize="x-small", loc="best")
        fig.tight_layout()
        self._show(fig)


def gait_step_panel(
    start: Solution | None = None,
    *,
    speed: float | None = None,
    step_length: float | None = None,
    speed_range: tuple = (0.8, 1.8, 0.05),
    step_length_range: tuple = (0.4, 0.8, 0.05),
    formulation: str | None = None,
    nodes: int | None = None,
    formulation_options: dict | None = None,
    verify: bool = True,
    **options,
) -> GaitStepPanel:
    """The walking step as a function of speed and step length: each slider release re-solves
    :func:`~dynopt_lite.examples.gait.step_problem` with :func:`dynopt_lite.solve`, warm started from
    the previous optimum, and reports the re-simulated landing error and the admissibility checks.

    Parameters
    ----------
    start : Solution, optional
        An optimum of ``step_problem`` to show first (no solve at construction, unless ``speed`` or
        ``step_length`` differ from its own) and to warm start from; its formulation, grid,
        formulation options, speed and step length are the defaults of the arguments below. Without it the
        panel solves once at construction, from
        :func:`~dynopt_lite.examples.gait.initial_guess`.
    speed, step_length : float, optional
        Starting slider values, m/s and m (default: the start's, else 1.2 m/s and 0.6 m).
    speed_range, step_length_range : (min, max, step)
        Slider ranges, m/s and m.
    formulation, nodes, formulation_options : optional
        Passed to :func:`dynopt_lite.solve` (default without a start: ``"hs"`` with
        ``{"accelerations": "variables"}`` at 61 nodes).
    verify : bool
        Re-simulate every optimum (off for quick exploration).
    **options
        Solver options passed to :func:`dynopt_lite.solve` (e.g. ``{"ipopt.max_iter": 200}``).

    Returns
    -------
    GaitStepPanel
        ``result`` is the last Solution; ``resimulation`` and ``admissibility`` its checks.
    """
    if start is not None and not isinstance(start, Solution):
        raise TypeError(f"gait_step_panel: start must be a Solution of step_problem; got {type(start).__name__}")
    if start is not None:
        start_length, start_speed = step_of(start)
        formulation = start.formulation if formulation is None else formulation
        nodes = start.nodes if nodes is None else nodes
        formulation_options = start.formulation_options if formulation_options is None else formulation_options
    else:
        start_length, start_speed = STEP_LENGTH, SPEED
        if formulation is None:
            formulation = "hs"
            formulation_options = {"accelerations": "variables"} if formulation_options is None else formulation_options
        nodes = 61 if nodes is None else nodes
    speed = start_speed if speed is None else float(speed)
    step_length = start_length if step_length is None else float(step_length)
    for name, value, (low, high, _) in (("speed", speed, speed_range), ("step_length", step_length, step_length_range)):
        if not low <= value <= high:
            raise ValueError(f"gait_step_panel: {name} {value!r} lies outside its slider range [{low}, {high}]")
    return GaitStepPanel(
        start,
        speed,
        step_length,
        speed_range,
        step_length_range,
        formulation,
        nodes,
        formulation_options,
        verify,
        options,
    )
