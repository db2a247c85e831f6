"""Solution: what a solve returns, and its a-posteriori verification by re-simulation."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .problem import Response
from .simulation import simulate


@dataclass
class Verification:
    """Re-simulation of an optimum with a tight-tolerance integrator.

    Attributes
    ----------
    peak : float or None
        True max |r(t)| of the min-max response over [0, T] (None without a peak cost).
    max_violation : dict
        Constraint group name to its worst violation between grid points (SI; 0 when satisfied).
    worst_time : dict
        Group name to the time (s) of that worst violation (None for untimed groups).
    trajectory : Trajectory
        The re-simulated trajectory.
    times : ndarray
        The fine time grid the checks used.
    """

    peak: float | None
    max_violation: dict
    worst_time: dict
    trajectory: object
    times: np.ndarray

    def worst(self, count: int = 3) -> list[tuple[str, float]]:
        """The ``count`` most violated groups, largest first."""
        items = sorted(self.max_violation.items(), key=lambda kv: -kv[1])
        return [kv for kv in items[:count] if kv[1] > 0]


@dataclass
class Solution:
    """Result of a solve (see DESIGN.md): design, cost, status, trajectories, stats, verify()."""

    problem: object
    formulation: str
    backend: str
    solver: str
    nodes: int
    design: dict
    cost: float
    status: str
    message: str
    success: bool
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    u: np.ndarray | None
    stats: dict
    violations: dict = field(default_factory=dict)
    violation_times: dict = field(default_factory=dict)
    interpolant: object = None
    z: np.ndarray | None = None
    formulation_options: dict = field(default_factory=dict)
    _verification: Verification | None = field(default=None, repr=False)

    @property
    def design_vector(self) -> np.ndarray:
        return np.array([self.design[name] for name in self.problem.design_names], dtype=float)

    def __call__(self, t):
        """Formulation-consistent interpolant: t -> (q, qd, qdd, u)."""
        return self.interpolant(t)

    def worst_violations(self, count: int = 3) -> list[tuple[str, float, float | None]]:
        """The most violated constraint groups at the grid points: (name, amount, time)."""
        items = sorted(self.violations.items(), key=lambda kv: -kv[1])
        return [(k, v, self.violation_times.get(k)) for k, v in items[:count] if v > 0]

    def verify(self, samples_per_interval: int = 20, rtol: float = 1e-10, atol: float = 1e-12) -> Verification:
        """Re-simulate the optimal design (and forces) and check every constraint group between grid
        points; the result is cached on the Solution."""
        if self._verification is not None:
            return self._verification
        problem = self.problem
        force = None
        if problem.model.nu:
            force = (lambda t: self.interpolant(t)[3])
        state = problem.initial_state if problem.initial_state is not None else (self.q[:, 0], self.qd[:, 0])
        trajectory = simulate(problem, self.design_vector, force=force, initial_state=state,
                              rtol=rtol, atol=atol)
        times = np.linspace(0.0, problem.horizon, (self.nodes - 1) * samples_per_interval + 1)
        q, qd, qdd, u = trajectory(times)
        params = problem.parameters(self.design_vector)
        response = Response(times, q, qd, qdd, u, params)
        violation, worst_time = {}, {}
        for pc in problem.path_constraints:
            values = np.atleast_2d(np.real(pc.fn(response)))
            lower = np.broadcast_to(pc.lower, (pc.size,))[:, None]
            upper = np.broadcast_to(pc.upper, (pc.size,))[:, None]
            excess = np.maximum(np.maximum(lower - values, values - upper), 0.0).max(axis=0)
            violation[pc.name] = float(excess.max())
            worst_time[pc.name] = float(times[int(np.argmax(excess))])
        for dc in problem.design_constraints:
            values = np.real(np.ravel(np.array(dc.fn(params), dtype=complex)))
            excess = np.maximum(np.maximum(np.broadcast_to(dc.lower, values.shape) - values,
                                           values - np.broadcast_to(dc.upper, values.shape)), 0.0)
            violation[dc.name], worst_time[dc.name] = float(excess.max()), None
        for bc in problem.all_boundary_conditions:
            values = np.real(np.ravel(bc.fn(q[:, 0], qd[:, 0], q[:, -1], qd[:, -1], params)))
            excess = np.maximum(np.maximum(np.broadcast_to(bc.lower, values.shape) - values,
                                           values - np.broadcast_to(bc.upper, values.shape)), 0.0)
            violation[bc.name], worst_time[bc.name] = float(excess.max()), None
        peak = None
        if problem.cost is not None and problem.cost.peak is not None:
            r = np.abs(np.real(np.ravel(problem.cost.peak(response))))
            peak = float(r.max())
            bound = self.z[self.stats["peak_index"]] if self.z is not None else self.cost
            violation[problem.cost.peak_name] = max(0.0, peak - float(bound))
            worst_time[problem.cost.peak_name] = float(times[int(np.argmax(r))])
        self._verification = Verification(peak, violation, worst_time, trajectory, times)
        return self._verification

    def summary(self) -> str:
        """One-paragraph human summary."""
        design = ", ".join(f"{k} = {v:.6g}" for k, v in self.design.items())
        text = (f"{self.formulation}/{self.backend}/{self.solver} with {self.nodes} nodes: {self.status} "
                f"(cost {self.cost:.6g}; {self.stats.get('iterations')} iterations, "
                f"{self.stats.get('wall_time_s', float('nan')):.3g} s)")
        if design:
            text += f"\n  design: {design}"
        worst = [w for w in self.worst_violations() if not self.success or w[1] > 1e-6]
        if worst:
            text += "\n  worst violations at the grid points: " + "; ".join(
                f"{name} by {amount:.3g}" + (f" at t = {time:.4g} s" if time is not None else "")
                for name, amount, time in worst)
        return text
