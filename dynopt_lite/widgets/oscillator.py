"""The oscillator's panels for lessons 01 (presentation only).

    oscillator_explorer()   designing by hand: sliders k, c -> simulated response, peak force, limit
    isolator_resolver()     the optimum as a function of the displacement limit, formulation, nodes,
                            collecting the trade-off curve (peak force against limit) as the limit moves

Both follow :mod:`dynopt_lite.widgets.base`: they call :func:`dynopt_lite.simulate`,
:func:`dynopt_lite.solve` and :meth:`Solution.verify`, and evaluate the problem's own cost and
constraint functions on the result. Tests drive them without a browser by setting ``.value``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np

from ..api import solve
from ..examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT, isolator_problem
from ..formulations import FORMULATIONS
from ..problem import Problem, Response
from ..results import Solution, Verification
from ..simulation import simulate
from .base import LABEL_STYLE, Panel, nice_step, release_slider, solve_status

__all__ = ["HandDesign", "IsolatorResolver", "OscillatorExplorer", "isolator_resolver", "oscillator_explorer"]


# -- designing by hand -------------------------------------------------------------------------
@dataclass
class HandDesign:
    """The response of one hand-picked design (what :class:`OscillatorExplorer` computes).

    Attributes
    ----------
    design : dict
        Design variable name to value (SI).
    response : Response
        Simulated trajectory at ``samples`` equally spaced times on [0, T].
    peak : float or None
        max_t |r(t)| of the problem's min-max cost function (the transmitted force, N).
    peak_displacement : float
        max_t |q(t)| over all coordinates, m.
    displacement_limit : float or None
        Upper bound of the path constraint named ``"displacement"``, m (None without one).
    violations : dict
        Path-constraint name to its worst violation on the sampled times (0 when satisfied).
    """

    design: dict
    response: Response
    peak: float | None
    peak_displacement: float
    displacement_limit: float | None
    violations: dict

    @property
    def feasible(self) -> bool:
        """True when every path constraint holds on the sampled times."""
        return all(v <= 0.0 for v in self.violations.values())


class OscillatorExplorer(Panel):
    """Sliders for the design variables of a problem; shows the simulated q(t), qdd(t), the peak of
    the min-max cost function and the displacement limit. Built by :func:`oscillator_explorer`."""

    def __init__(self, problem: Problem, samples: int = 801):
        if not problem.design:
            raise ValueError(f"oscillator_explorer: problem {problem.name!r} has no design variables")
        self.problem, self.samples = problem, int(samples)
        units = problem.model.parameter_units
        self.sliders = {}
        for d in problem.design:
            slider = release_slider(
                w.FloatSlider,
                d.start,
                (d.lower, d.upper, nice_step(d.lower, d.upper)),
                f"{d.name} ({units.get(d.name, '-')})",
                readout_format=".3g",
            )
            self.sliders[d.name] = slider
            setattr(self, d.name, slider)  # panel.k, panel.c
        self._assemble(list(self.sliders.values()))
        self.update()

    def update(self) -> None:
        """Simulate the slider design and redraw."""
        try:
            self.result = self._evaluate()
            self.error = None
        except Exception as exc:  # show the message in the panel rather than in a log
            self._fail(exc)
            return
        self._draw(self.result)

    def _evaluate(self) -> HandDesign:
        problem = self.problem
        design = np.array([self.sliders[d.name].value for d in problem.design])
        trajectory = simulate(problem, design, rtol=1e-9, atol=1e-12, max_step=problem.horizon / 200)
        t = np.linspace(0.0, problem.horizon, self.samples)
        q, qd, qdd, u = trajectory(t)
        response = Response(t, q, qd, qdd, u, problem.parameters(design))
        peak = None
        if problem.cost is not None and problem.cost.peak is not None:
            peak = float(np.max(np.abs(problem.cost.peak(response))))
        violations, limit = {}, None
        for pc in problem.path_constraints:
            values = np.atleast_2d(pc.fn(response))
            lower = np.broadcast_to(pc.lower, (pc.size,))[:, None]
            upper = np.broadcast_to(pc.upper, (pc.size,))[:, None]
            violations[pc.name] = float(np.max(np.maximum(np.maximum(lower - values, values - upper), 0.0)))
            if pc.name == "displacement":
                limit = float(np.max(upper))
        return HandDesign(
            dict(zip(problem.design_names, map(float, design))),
            response,
            peak,
            float(np.max(np.abs(q))),
            limit,
            violations,
        )

    def _draw(self, result: HandDesign) -> None:
        r = result.response
        fig, (ax_q, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 4.5))
        ax_q.plot(r.t, r.q[0], label="q(t)")
        if result.displacement_limit is not None:
            for sign in (1, -1):
                ax_q.axhline(sign * result.displacement_limit, color="C3", ls="--", label="limit" if sign > 0 else None)
        ax_q.set_ylabel("q (m)")
        ax_q.legend(loc="upper right")
        ax_a.plot(r.t, r.qdd[0], color="C1")
        ax_a.set_ylabel("qdd (m/s²)")
        ax_a.set_xlabel("t (s)")
        design = ", ".join(f"{k} = {v:.3g}" for k, v in result.design.items())
        ax_q.set_title(design)
        fig.tight_layout()
        verdict = (
            "<span style='color:#070'>feasible</span>"
            if result.feasible
            else "<span style='color:#b00'>violates "
            + ", ".join(f"{k} by {v:.3g}" for k, v in result.violations.items() if v > 0)
            + "</span>"
        )
        peak = "" if result.peak is None else f"max |{self.problem.cost.peak_name}| = <b>{result.peak:.4g}</b>; "
        limit = "" if result.displacement_limit is None else f" (limit {result.displacement_limit:.3g} m)"
        self.status.value = f"{peak}max |q| = {result.peak_displacement:.4g} m{limit}: {verdict}"
        self._show(fig)


def oscillator_explorer(problem: Problem | None = None, samples: int = 801) -> OscillatorExplorer:
    """Designing by hand: one slider per design variable (for the isolator: ``panel.k`` in N/m and
    ``panel.c`` in N s/m); each release re-simulates with :func:`dynopt_lite.simulate`.

    Parameters
    ----------
    problem : Problem, optional
        Default: :func:`dynopt_lite.examples.oscillator.isolator_problem` (the design starts at the
        problem's starting values, the slider ranges are the design bounds).
    samples : int
        Number of equally spaced times on [0, T] at which the response is drawn and checked.

    Returns
    -------
    OscillatorExplorer
        ``result`` is a :class:`HandDesign` (peak transmitted force, max |q|, the limit).
    """
    return OscillatorExplorer(isolator_problem() if problem is None else problem, samples)


# -- re-solving the design problem ---------------------------------------------------------------
class IsolatorResolver(Panel):
    """Re-solve a design problem when its displacement limit, formulation or grid changes, warm
    started from the previous optimum. Built by :func:`isolator_resolver`."""

    def __init__(
        self,
        problem_factory: Callable[..., Problem],
        limit: float,
        limit_range: tuple,
        formulation: str,
        formulations,
        nodes: int,
        nodes_range: tuple,
        backend: str,
        solver: str | None,
    ):
        self.problem_factory, self.backend, self.solver = problem_factory, backend, solver
        self.limit = release_slider(
            w.FloatSlider, limit, (limit_range[0], limit_range[1], 0.01), "displacement limit (m)", readout_format=".2f"
        )
        self.formulation = w.Dropdown(
            options=list(formulations), value=formulation, description="formulation", style=LABEL_STYLE
        )
        self.nodes = release_slider(w.IntSlider, nodes, nodes_range, "nodes")
        self.verification: Verification | None = None
        self.warm_started = False
        self.tradeoff: dict[tuple[str, int], dict[float, float]] = {}
        self._last_success: Solution | None = None
        self._assemble([self.limit, self.formulation, self.nodes])
        self.update()

    def update(self) -> None:
        """Solve with the current settings (warm start from the last successful optimum), verify,
        redraw."""
        guess = self._last_success if self._last_success is not None else "simulation"
        try:
            problem = self.problem_factory(displacement_limit=self.limit.value)
            solution = solve(
                problem, self.formulation.value, self.nodes.value, self.backend, self.solver, initial_guess=guess
            )
            check = solution.verify()
        except Exception as exc:
            self._fail(exc)
            return
        self.result, self.verification, self.error = solution, check, None
        self.warm_started = isinstance(guess, Solution)
        if solution.success:
            self._last_success = solution
            self.tradeoff.setdefault((solution.formulation, solution.nodes), {})[float(self.limit.value)] = float(
                solution.cost
            )
        self._draw(solution, check)

    def _draw(self, solution: Solution, check: Verification) -> None:
        problem = solution.problem
        design = ", ".join(f"{k} = {v:.4g}" for k, v in solution.design.items())
        worst = ", ".join(f"{name} {amount:.2g}" for name, amount in check.max_violation.items())
        self.status.value = solve_status(
            solution,
            self.warm_started,
            (
                f"design: <b>{design}</b>; cost {solution.cost:.5g}<br>"
                f"verify(): true peak {check.peak if check.peak is None else format(check.peak, '.5g')}, "
                f"worst violations between grid points: {worst}"
            ),
        )
        fig = plt.figure(figsize=(12, 4.5))
        grid = fig.add_gridspec(2, 2, width_ratios=[1.5, 1])
        ax_q = fig.add_subplot(grid[0, 0])
        ax_f = fig.add_subplot(grid[1, 0], sharex=ax_q)
        ax_t = fig.add_subplot(grid[:, 1])
        fine = check.times
        q_fine = check.trajectory(fine)[0]
        ax_q.plot(fine, q_fine[0], color="C0", lw=1, label="re-simulation")
        ax_q.plot(solution.t, solution.q[0], ".", color="C0", ms=3, label=f"{solution.formulation} nodes")
        for sign in (1, -1):
            ax_q.axhline(sign * self.limit.value, color="C3", ls="--", label="limit" if sign > 0 else None)
        ax_q.set_ylabel("q (m)")
        ax_q.legend(loc="lower right", fontsize="small")
        if problem.cost is not None and problem.cost.peak is not None:
            p = problem.parameters(solution.design_vector)
            force = problem.cost.peak(Response(solution.t, solution.q, solution.qd, solution.qdd, solution.u, p))
            ax_f.plot(solution.t, np.ravel(force), color="C1")
            for sign in (1, -1):
                ax_f.axhline(sign * solution.cost, color="C1", ls=":")
            ax_f.set_ylabel(problem.cost.peak_name)
        ax_f.set_xlabel("t (s)")
        for (formulation, nodes), points in self.tradeoff.items():
            limits = np.array(sorted(points))
            ax_t.plot(limits, [points[v] for v in limits], "o-", ms=4, label=f"{formulation}, {nodes} nodes")
        if solution.success:
            ax_t.plot([self.limit.value], [solution.cost], "o", mfc="none", mec="k", ms=11)
        ax_t.set_xlabel("displacement limit (m)")
        ax_t.set_ylabel(f"optimal {problem.cost.peak_name if problem.cost and problem.cost.peak_name else 'cost'}")
        ax_t.set_title("trade-off: the limits tried so far", fontsize=9)
        if self.tradeoff:
            ax_t.legend(fontsize="small")
        fig.tight_layout()
        self._show(fig)


def isolator_resolver(
    problem_factory: Callable[..., Problem] = isolator_problem,
    limit: float = ISOLATOR_DISPLACEMENT_LIMIT,
    limit_range: tuple = (0.2, 1.0),
    formulation: str = "tr",
    formulations=FORMULATIONS,
    nodes: int = 101,
    nodes_range: tuple = (21, 401, 10),
    backend: str = "casadi",
    solver: str | None = None,
) -> IsolatorResolver:
    """The optimum as a function of the displacement limit: a slider for the limit, a dropdown for the
    formulation and a slider for the number of nodes; each change re-solves with
    :func:`dynopt_lite.solve`, warm started from the previous optimum, and checks it with ``verify()``.

    Parameters
    ----------
    problem_factory : callable
        ``problem_factory(displacement_limit=...)`` returns the Problem (default: the isolator).
    limit, limit_range : float, (min, max)
        Starting displacement limit and slider range, m.
    formulation, formulations : str, sequence of str
        Starting formulation and the dropdown's choices.
    nodes, nodes_range : int, (min, max, step)
        Starting number of grid points N + 1 and slider range.
    backend, solver : str
        Passed to :func:`dynopt_lite.solve`.

    Returns
    -------
    IsolatorResolver
        ``result`` is the last Solution and ``verification`` its Verification; ``tradeoff`` maps
        (formulation, nodes) to {displacement limit (m): optimal cost} of every successful solve.
    """
    return IsolatorResolver(
        problem_factory, limit, limit_range, formulation, formulations, nodes, nodes_range, backend, solver
    )
