"""Solution: what a solve returns, and its a-posteriori verification by re-simulation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .problem import Problem, Response
from .simulation import simulate
from .validation import check_array, check_finite_scalar, check_int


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
    """Result of a solve: design, cost, status, trajectories, stats, verify().

    Attributes (besides the self-explaining ones)
    ----------
    multipliers : dict
        The Lagrange multipliers at the solution in the problem's units, per constraint group (name ->
        one value per row, in the group's row order: the rows of ``constraint_values``, flattened) and
        per bounded block of the decision vector (``"bounds:design"``, ``"bounds:u"``,
        ``"bounds:peak"``: one value per entry, column by column). The one sign convention: they
        make the Lagrangian ``L = J + sum_i mu_i g_i + sum_j nu_j z_j`` stationary, so a multiplier is
        positive at an active upper bound, negative at an active lower bound and zero on a slack row,
        and it is minus the derivative of the optimal cost J* with respect to that bound: for a limit
        that moves all its active bounds outward, ``|dJ*/d limit| = sum |mu|`` over its rows (see
        :func:`dynopt_lite.multipliers.multiplier_sum`). Units: cost units per unit of the row
        (dynamics rows: per unit of their residual). Empty when the solver returned none.
    history : list of dict
        One entry per iteration, entry 0 the starting point (so ``len(history) ==
        stats["iterations"] + 1``): ``iteration``, ``objective`` (the cost, in its units),
        ``primal_infeasibility`` (largest violation, in the solver's scaled rows) and, where the solver
        reports them, ``dual_infeasibility``, ``barrier_parameter`` (IPOPT, trust-constr),
        ``step_length`` (IPOPT), ``step_norm`` (IPOPT, sqpmethod), ``trust_radius`` (trust-constr).
        Empty when not recorded.
    """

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
    multipliers: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    _verifications: dict = field(default_factory=dict, repr=False)

    @property
    def design_vector(self) -> np.ndarray:
        return np.array([self.design[name] for name in self.problem.design_names], dtype=float)

    def __call__(self, t):
        """Formulation-consistent interpolant: t -> (q, qd, qdd, u)."""
        return self.interpolant(t)

    def worst_violations(self, count: int = 3) -> list[tuple[str, float, float | None]]:
        """The most violated constraint groups at the grid points: (name, amount, time), largest first;
        amounts at round-off level (:data:`dynopt_lite.feasibility.NEGLIGIBLE_VIOLATION`) left out."""
        from .feasibility import significant_violations

        items = sorted(significant_violations(self.violations).items(), key=lambda kv: -kv[1])
        return [(k, v, self.violation_times.get(k)) for k, v in items[:count]]

    def response(self) -> Response:
        """The solution at the grid points as a Response (what the problem's functions receive)."""
        return Response(self.t, self.q, self.qd, self.qdd, self.u, self.problem.parameters(self.design_vector))

    def verify(self, samples_per_interval: int = 20, rtol: float = 1e-10, atol: float = 1e-12) -> Verification:
        """Re-simulate the optimal design (and forces) and check every constraint group between grid
        points (see :func:`check_design`); the result is cached on the Solution per set of arguments.

        ``samples_per_interval`` : int >= 1, check times per grid interval; ``rtol``, ``atol`` :
        finite positive tolerances of the integrator."""
        samples_per_interval = check_int(
            "samples_per_interval (check times per grid interval)", samples_per_interval, 1
        )
        rtol = check_finite_scalar("rtol (relative tolerance of the re-simulation)", rtol, positive=True)
        atol = check_finite_scalar("atol (absolute tolerance of the re-simulation)", atol, positive=True)
        key = (samples_per_interval, rtol, atol)
        if key not in self._verifications:
            problem = self.problem
            force = (lambda t: self.interpolant(t)[3]) if problem.model.nu else None
            state = problem.initial_state if problem.initial_state is not None else (self.q[:, 0], self.qd[:, 0])
            bound = (
                self.z[self.stats["peak_index"]]
                if self.z is not None and self.stats.get("peak_index") is not None
                else self.cost
            )
            self._verifications[key] = check_design(
                problem,
                self.design_vector,
                force=force,
                initial_state=state,
                peak_bound=float(bound),
                samples=(self.nodes - 1) * samples_per_interval + 1,
                rtol=rtol,
                atol=atol,
            )
        return self._verifications[key]

    def summary(self) -> str:
        """One-paragraph human summary."""
        design = ", ".join(f"{k} = {v:.6g}" for k, v in self.design.items())
        text = (
            f"{self.formulation}/{self.backend}/{self.solver} with {self.nodes} nodes: {self.status} "
            f"(cost {self.cost:.6g}; {self.stats.get('iterations')} iterations, "
            f"{self.stats.get('wall_time_s', float('nan')):.3g} s)"
        )
        if design:
            text += f"\n  design: {design}"
        worst = [w for w in self.worst_violations() if not self.success or w[1] > 1e-6]
        if worst:
            text += "\n  worst violations at the grid points: " + "; ".join(
                f"{name} by {amount:.3g}" + (f" at t = {time:.4g} s" if time is not None else "")
                for name, amount, time in worst
            )
        return text

    def error_estimate(self, points: int = 7):
        """Error estimate per grid interval along the interpolant (``points`` Gauss-Legendre points per
        interval): see :func:`dynopt_lite.error_estimate.estimate_error`."""
        from .error_estimate import estimate_error

        return estimate_error(self, points)


def _excess(values, lower, upper):
    values = np.real(np.asarray(values, dtype=complex if np.iscomplexobj(values) else float))
    return np.maximum(np.maximum(np.asarray(lower) - values, values - np.asarray(upper)), 0.0)


def check_design(
    problem,
    design=None,
    force=None,
    initial_state=None,
    peak_bound: float | None = None,
    samples: int = 2001,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> Verification:
    """Simulate a design with a tight-tolerance integrator and check every constraint group.

    Parameters
    ----------
    problem : Problem
    design : array, optional
        Design variable values (default: the problem's starting design).
    force : callable t -> (nu, K), optional
        Force history (default: the problem's constant starting forces).
    initial_state : (q0, qd0), optional
        Default: the problem's initial state.
    peak_bound : float, optional
        The artificial variable beta of a solution; its group's violation is max |r(t)| - beta.
        Without it the peak group reports 0 and only ``peak`` is set.
    samples : int
        Number of uniformly spaced times on [0, T] where the constraints are checked (>= 2); a path
        constraint with ``ends=False`` is checked at those inside (0, T) only.
    rtol, atol : float
        Finite positive tolerances of the integrator.

    Returns
    -------
    Verification
        The true peak of the min-max response and the worst violation of each group (SI), with the
        time it occurs.
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a dynopt_lite Problem; got {type(problem).__name__}")
    design = (
        problem.design_start()
        if design is None
        else check_array("design (values of the design variables)", design, (len(problem.design_names),))
    )
    if force is not None and not callable(force):
        raise TypeError(f"force must be a callable t -> (nu, K) forces or None; got {type(force).__name__}")
    if peak_bound is not None and (
        isinstance(peak_bound, bool) or not isinstance(peak_bound, (int, float, np.integer, np.floating))
    ):
        raise TypeError(
            f"peak_bound (the peak variable beta) must be a real number or None; got "
            f"{type(peak_bound).__name__} {peak_bound!r}"
        )
    samples = check_int("samples (check times on [0, T])", samples, 2)
    rtol = check_finite_scalar("rtol (relative tolerance of the re-simulation)", rtol, positive=True)
    atol = check_finite_scalar("atol (absolute tolerance of the re-simulation)", atol, positive=True)
    trajectory = simulate(problem, design, force=force, initial_state=initial_state, rtol=rtol, atol=atol)
    times = np.linspace(0.0, problem.horizon, samples)
    q, qd, qdd, u = trajectory(times)
    params = problem.parameters(design)
    response = Response(times, q, qd, qdd, u, params)
    violation, worst_time = {}, {}
    for pc in problem.path_constraints:
        values = np.atleast_2d(np.real(pc.fn(response)))
        excess = _excess(
            values, np.broadcast_to(pc.lower, (pc.size,))[:, None], np.broadcast_to(pc.upper, (pc.size,))[:, None]
        ).max(axis=0)
        # where the problem imposes it: without t = 0 and T for ends=False (the boundary groups check those)
        imposed = pc.imposed(times, problem.horizon)
        excess, at = excess[imposed], times[imposed]
        violation[pc.name] = float(excess.max()) if excess.size else 0.0
        worst_time[pc.name] = float(at[int(np.argmax(excess))]) if excess.size else None
    for dc in problem.design_constraints:
        values = np.real(np.ravel(np.array(dc.fn(params), dtype=complex)))
        violation[dc.name] = float(_excess(values, dc.lower, dc.upper).max())
        worst_time[dc.name] = None
    for bc in problem.all_boundary_conditions:
        values = np.real(np.ravel(bc.fn(q[:, 0], qd[:, 0], q[:, -1], qd[:, -1], params)))
        violation[bc.name] = float(_excess(values, bc.lower, bc.upper).max())
        worst_time[bc.name] = None
    peak = None
    if problem.cost is not None and problem.cost.peak is not None:
        r = np.abs(np.real(np.ravel(problem.cost.peak(response))))
        peak = float(r.max())
        violation[problem.cost.peak_name] = max(0.0, peak - peak_bound) if peak_bound is not None else 0.0
        worst_time[problem.cost.peak_name] = float(times[int(np.argmax(r))])
    return Verification(peak, violation, worst_time, trajectory, times)
