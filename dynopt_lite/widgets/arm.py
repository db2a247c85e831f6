"""A panel for the lifting arm of lesson 10: load mass, duration and target sliders that re-solve
(presentation only).

    arm_lift_panel()   sliders m_load (kg), T (s) and the target (x, y, z in m) -> the lift of
                       :func:`dynopt_lite.examples.arm.lifting_problem` re-solved with
                       :func:`dynopt_lite.solve`, warm started from the previous optimum (stretched to
                       the new duration), and checked by :func:`~dynopt_lite.examples.arm.resimulate_windows`

The panel follows :mod:`dynopt_lite.widgets.base`: it holds its widgets as attributes (``load_mass``,
``duration``, ``target_x``, ``target_y``, ``target_z``; ``continuous_update=False``), ``output``,
``status``, ``widget``, ``result`` (the last Solution), ``resimulation`` (the dict of the windowed
re-simulation, or None with ``verify=False``), ``warm_started``, ``warm`` (the
:class:`~dynopt_lite.widgets.base.WarmStart` holding the formulation, grid, options and last optimum)
and ``update()``, the callback every slider triggers. Tests drive it without a browser by setting
``.value``.

Why not :class:`dynopt_lite.resolve.Resolver`: the load mass alone could be an NLP parameter, but a
new duration changes the grid spacing baked into every defect and the target is a number inside the
``final_grip_position`` condition; so each move builds the NLP afresh and only the starting point is
reused.
"""

from __future__ import annotations

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..examples.arm import TARGET, initial_guess, lifting_problem, resimulate_windows, target_grip
from ..models.arm import grip_position, joint_positions
from ..results import Solution
from .base import Panel, WarmStart, release_slider, solve_status

__all__ = ["ArmLiftPanel", "arm_lift_panel"]


def _settings(solution: Solution) -> tuple:
    problem = solution.problem
    return (
        float(problem.model.parameters["load_mass"]),
        float(problem.horizon),
        tuple(float(v) for v in np.round(target_grip(problem), 9)),
    )


class ArmLiftPanel(Panel):
    """Re-solve the lift when the load mass, the duration or the target changes. Built by
    :func:`arm_lift_panel`."""

    def __init__(
        self,
        start: Solution | None,
        load_mass: float,
        duration: float,
        target: tuple,
        formulation: str,
        nodes: int,
        formulation_options: dict | None,
        verify: bool,
        options: dict,
    ):
        self.warm = WarmStart(formulation, nodes, formulation_options, options)
        self.verify = bool(verify)

        def slider(value, low, high, step, description):
            return release_slider(w.FloatSlider, value, (low, high, step), description, readout_format=".2f")

        self.load_mass = slider(load_mass, 0.0, 6.0, 0.5, "load mass (kg)")
        self.duration = slider(duration, 0.6, 2.0, 0.1, "duration T (s)")
        self.target_x = slider(target[0], 0.30, 0.55, 0.05, "target x (m)")
        self.target_y = slider(target[1], -0.35, 0.0, 0.05, "target y (m)")
        self.target_z = slider(target[2], 0.0, 0.35, 0.05, "target z (m)")
        self.resimulation: dict | None = None
        self.warm_started = False
        self._assemble([self.load_mass, self.duration], [self.target_x, self.target_y, self.target_z])
        if start is not None:
            self.warm.remember(start)  # the first warm start
        if start is not None and np.allclose(
            np.hstack(_settings(start)[:2] + _settings(start)[2]),
            np.hstack((load_mass, duration) + tuple(target)),
            atol=1e-9,
        ):
            self._accept(start, warm_started=False)  # show the given optimum without solving again
        else:
            self.update()

    @property
    def target(self) -> tuple:
        """The target of the sliders, m."""
        return (self.target_x.value, self.target_y.value, self.target_z.value)

    def update(self) -> None:
        """Solve the lift of the slider values (warm start from the last successful optimum; a cold
        start from :func:`~dynopt_lite.examples.arm.initial_guess` if that fails), check it, redraw."""
        try:
            problem = lifting_problem(self.load_mass.value, self.duration.value, self.target)
            self._accept(*self.warm.solve(problem, initial_guess(problem)))
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)

    def _accept(self, solution: Solution, warm_started: bool) -> None:
        windows = solution.nodes - 1
        self.resimulation = resimulate_windows(solution, windows=windows) if self.verify else None
        self.result, self.warm_started, self.error = solution, warm_started, None
        self._draw(solution)

    def _draw(self, solution: Solution) -> None:
        model = solution.problem.model
        load, duration, target = _settings(solution)
        check = (
            ""
            if self.resimulation is None
            else f"; re-simulated grip {1000 * self.resimulation['grip_distance']:.2g} mm from the target"
        )
        self.status.value = solve_status(
            solution,
            self.warm_started,
            f"load {load:.2f} kg, T = {duration:.2f} s: effort <b>{solution.cost:.5g}</b> s{check}",
        )
        fig, (ax_s, ax_u) = plt.subplots(1, 2, figsize=(10, 3.6))
        points = np.asarray(model_points(solution))
        for k in np.linspace(0, solution.nodes - 1, 6).round().astype(int):
            ax_s.plot(
                points[:, 0, k],
                points[:, 2, k],
                "-o",
                color="C0",
                ms=2,
                lw=1.2,
                alpha=0.3 + 0.7 * k / (solution.nodes - 1),
            )
        grip = grip_position(solution.q, model=model)
        ax_s.plot(grip[0], grip[2], ":", color="C1", label="grip path")
        ax_s.plot(target[0], target[2], "x", color="C3", ms=8, label="target")
        ax_s.set_aspect("equal")
        ax_s.set_xlabel("x forward (m)")
        ax_s.set_ylabel("z up (m)")
        ax_s.set_title("side view")
        ax_s.legend(fontsize="small", loc="lower right")
        ratio = solution.u / model.torque_limits[:, None]
        for row, name in enumerate(model.coordinate_names):
            ax_u.plot(solution.t, ratio[row], label=name.replace("_", " "))
        ax_u.set_xlabel("t (s)")
        ax_u.set_ylabel("tau / tau_max")
        ax_u.legend(fontsize="xx-small", ncol=2, loc="best")
        fig.tight_layout()
        self._show(fig)


def model_points(solution: Solution) -> np.ndarray:
    """SC, shoulder, elbow, wrist and grip points at the nodes, (5, 3, nodes), m."""
    return joint_positions(solution.q, model=solution.problem.model)


def arm_lift_panel(
    start: Solution | None = None,
    *,
    load_mass: float | None = None,
    duration: float | None = None,
    target=None,
    formulation: str | None = None,
    nodes: int | None = None,
    formulation_options: dict | None = None,
    verify: bool = True,
    **options,
) -> ArmLiftPanel:
    """The lift as a function of load mass, duration and target: each slider release re-solves
    :func:`~dynopt_lite.examples.arm.lifting_problem` with :func:`dynopt_lite.solve`.

    Parameters
    ----------
    start : Solution, optional
        An optimum of ``lifting_problem`` to show first (no solve at construction unless the other
        arguments differ from its own settings) and to warm start from; its formulation, grid and
        formulation options are the defaults. Without it the panel solves once at construction.
    load_mass, duration, target : optional
        Starting slider values, kg, s and m (default: the start's, else 2 kg, 1 s, ``TARGET``).
    formulation, nodes, formulation_options : optional
        Passed to :func:`dynopt_lite.solve` (default without a start: ``"tr"`` with
        ``{"accelerations": "variables"}`` at 11 nodes).
    verify : bool
        Re-simulate every optimum in one-interval windows (off for quick exploration).
    **options
        Solver options passed to :func:`dynopt_lite.solve`.
    """
    if start is not None and not isinstance(start, Solution):
        raise TypeError(f"arm_lift_panel: start must be a Solution of lifting_problem; got {type(start).__name__}")
    if start is not None:
        start_load, start_duration, start_target = _settings(start)
        formulation = start.formulation if formulation is None else formulation
        nodes = start.nodes if nodes is None else nodes
        formulation_options = start.formulation_options if formulation_options is None else formulation_options
    else:
        start_load, start_duration, start_target = 2.0, 1.0, TARGET
        if formulation is None:
            formulation = "tr"
            formulation_options = {"accelerations": "variables"} if formulation_options is None else formulation_options
        nodes = 11 if nodes is None else nodes
    load_mass = start_load if load_mass is None else float(load_mass)
    duration = start_duration if duration is None else float(duration)
    target = tuple(start_target if target is None else (float(v) for v in target))
    if len(target) != 3:
        raise ValueError(f"arm_lift_panel: target must be 3 coordinates in m; got {target!r}")
    for name, value, low, high in (
        ("load_mass", load_mass, 0.0, 6.0),
        ("duration", duration, 0.6, 2.0),
        ("target x", target[0], 0.30, 0.55),
        ("target y", target[1], -0.35, 0.0),
        ("target z", target[2], 0.0, 0.35),
    ):
        if not low <= value <= high:
            raise ValueError(f"arm_lift_panel: {name} {value!r} lies outside its slider range [{low}, {high}]")
    return ArmLiftPanel(start, load_mass, duration, target, formulation, nodes, formulation_options, verify, options)
