"""A panel for lesson 09: re-solve the suspension design when a slider moves (presentation only).

    suspension_panel()   sliders for bump height h (m), speed v (m/s), seat-travel limit (m), a
                         formulation and a grid size; each change re-solves through
                         :class:`dynopt_lite.resolve.Resolver` (NLP built once per formulation and grid,
                         ``h`` and ``v`` as NLP parameters, the limit as new bounds, warm start).

The panel follows :mod:`dynopt_lite.widgets.base`: widgets as attributes (``height``, ``speed``,
``seat_travel``, ``formulation``, ``nodes``; ``continuous_update=False``), ``status``, ``output``,
``widget``, ``result`` (the last Solution), ``verification`` (its ``verify()``), ``usage`` (the
fraction of its limit each constraint group uses in the re-simulation) and ``update()``. Tests set
``.value`` without a browser.
"""

from __future__ import annotations

import ipywidgets as w
import matplotlib.pyplot as plt

from ..compare import SOLVER_OPTIONS
from ..examples.suspension import group_limits, suspension_problem
from ..resolve import Resolver
from .base import Panel, constraint_usage, release_slider, solve_status

__all__ = ["SuspensionPanel", "suspension_panel"]


class SuspensionPanel(Panel):
    """Bump height, speed, seat-travel limit, formulation and grid -> the optimal design."""

    def __init__(
        self,
        formulation: str = "cd",
        nodes: int = 101,
        node_choices=(101, 201, 401, 801),
        formulations=("cd", "tr", "hs", "newmark", "hermite", "spline"),
        **options,
    ):
        self.options = {**SOLVER_OPTIONS["ipopt"], "ipopt.max_iter": 500, **options}
        self._resolvers: dict = {}
        self.verification = None
        self.usage: dict = {}
        self.height = release_slider(w.FloatSlider, 0.05, (0.02, 0.08, 0.005), "bump h (m)", readout_format=".3f")
        self.speed = release_slider(w.FloatSlider, 10.0, (5.0, 20.0, 1.0), "speed v (m/s)")
        self.seat_travel = release_slider(
            w.FloatSlider, 0.01, (0.005, 0.03, 0.001), "seat travel limit (m)", readout_format=".3f"
        )
        self.formulation = w.Dropdown(options=list(formulations), value=formulation, description="formulation")
        choices = sorted(set(node_choices) | {int(nodes)})
        self.nodes = w.Dropdown(options=choices, value=int(nodes), description="nodes N + 1")
        self._assemble([self.height, self.speed, self.seat_travel], [self.formulation, self.nodes])
        self.update()

    def problem(self):
        """The suspension problem of the current slider values."""
        return suspension_problem(h=self.height.value, v=self.speed.value, seat_travel=self.seat_travel.value)

    def _resolver(self, problem) -> Resolver:
        key = (self.formulation.value, self.nodes.value)
        if key not in self._resolvers:
            self._resolvers[key] = Resolver(problem, key[0], key[1], parameters=("h", "v"), **self.options)
        return self._resolvers[key]

    def update(self) -> None:
        """Re-solve for the current values (warm start from the previous optimum), re-simulate the
        optimum with ``verify()``, redraw."""
        try:
            problem = self.problem()
            solution = self._resolver(problem).solve(problem)
            check = solution.verify()
            usage = constraint_usage(solution, check)
        except Exception as exc:  # show the message in the panel
            self._fail(exc)
            return
        self.result, self.verification, self.usage, self.error = solution, check, usage, None
        limits = group_limits(problem)
        relative = {name: check.max_violation.get(name, 0.0) / limit for name, limit in limits.items()}
        worst = max(relative, key=relative.get)
        peak = (
            ""
            if check.peak is None
            else (
                f"verify(): true peak {check.peak:.4g} m/s² "
                f"({100 * (check.peak / solution.cost - 1):+.1f} % of the cost); "
            )
        )
        design = ", ".join(f"{k} = {v:.4g}" for k, v in solution.design.items())
        self.status.value = solve_status(
            solution,
            details=(
                f"peak seat acceleration <b>{solution.cost:.4g}</b> m/s²<br>{design}<br>{peak}worst violation "
                f"between grid points / limit: {worst} {relative[worst]:.2%}"
            ),
        )
        fig, (ax, ax_u) = plt.subplots(1, 2, figsize=(11, 3.2), gridspec_kw={"width_ratios": [1.6, 1]})
        fine = check.times
        ax.plot(fine, check.trajectory(fine)[2][0], color="C0", lw=1, label="re-simulation")
        ax.plot(solution.t, solution.qdd[0], ".", color="C1", ms=3, label=f"{solution.formulation} nodes")
        ax.axhline(solution.cost, color="0.5", ls=":")
        ax.axhline(-solution.cost, color="0.5", ls=":")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("seat acceleration zdd1 (m/s²)")
        ax.legend(loc="upper right", fontsize="small")
        names = list(usage)
        ax_u.barh(
            names, [usage[name] for name in names], color=["C3" if usage[name] > 1 + 1e-3 else "C0" for name in names]
        )
        ax_u.axvline(1.0, color="k", lw=0.8)
        ax_u.invert_yaxis()
        ax_u.set_xlabel("re-simulated max / limit")
        ax_u.tick_params(axis="y", labelsize=8)
        fig.tight_layout()
        self._show(fig)


def suspension_panel(formulation: str = "cd", nodes: int = 101, **options) -> SuspensionPanel:
    """The panel of lesson 09 (see the module docstring); ``options`` go to IPOPT via CasADi."""
    return SuspensionPanel(formulation, nodes, **options)
