"""Solution: what a solve returns, and its a-posteriori verification by re-simulation.

:meth:`Solution.verify` re-simulates the optimal design and forces with a tight-tolerance integrator
(in windows started from the grid states when the motion is open-loop unstable: see
:mod:`dynopt_lite.simulation`), checks every constraint group between the grid points, the boundary
conditions and the cost, and gives a verdict by the one rule of :mod:`dynopt_lite.verdict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import verdict
from .problem import Problem, Response
from .simulation import WINDOW_GROWTH, growth_rates, simulate, simulate_windows, window_starts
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
    verified : bool or None
        The verdict (:func:`dynopt_lite.verdict.judge`): False when a path or design constraint, a
        boundary condition or the cost misses by more than
        :data:`~dynopt_lite.verdict.VERIFICATION_TOLERANCE` of its scale; None when there is nothing
        to judge.
    reason : str
        Which quantity decides the verdict, by how much and when.
    misses : dict
        Name -> :class:`~dynopt_lite.verdict.Miss` of every judged quantity (``"cost"`` for the cost).
    cost : float or None
        The cost of the re-simulated motion (None without a cost or without the solver's cost to
        judge it against).
    window : float
        Length of the re-simulation windows, s (inf: one replay over [0, T]).
    growth_rate : float or None
        Largest real part of the eigenvalues of the linearized dynamics along the solution, 1/s,
        from which ``window`` was chosen (None when the window was given).
    """

    peak: float | None
    max_violation: dict
    worst_time: dict
    trajectory: object
    times: np.ndarray
    verified: bool | None = None
    reason: str = ""
    misses: dict = field(default_factory=dict)
    cost: float | None = None
    window: float = math.inf
    growth_rate: float | None = None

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
        (dynamics rows: per unit of their residual). Empty when the solver returned none. With a free
        horizon, ``"bounds:horizon"`` is the multiplier nu_T of T's bounds, and the rows of a
        formulation's velocity relations carry the factor r = T / T_0 of the normalized grid.
    stats : dict
        Iterations, times, sizes (see :func:`dynopt_lite.session.solution_of`); with a free horizon
        also ``horizon_s``, the optimal T (s), and ``horizon_hamiltonian``, dL_rest/dT (cost units per
        s): the derivative in T of the Lagrangian without the time term w T, from the multipliers, the
        discrete Hamiltonian at the final time. Transversality makes it -w - nu_T: -1 for minimum time
        (``Cost(time=1.0)``) with T inside its bounds (:mod:`dynopt_lite.horizon`).
    problem : Problem
        The solved problem; with a free horizon the same problem with the horizon fixed at the optimal
        T (:meth:`~dynopt_lite.problem.Problem.at_horizon`), so ``verify()`` and the interpolant live on
        [0, T*].
    history : list of dict
        One entry per iteration, entry 0 the starting point (so ``len(history) ==
        stats["iterations"] + 1``): ``iteration``, ``objective`` (the cost, in its units),
        ``primal_infeasibility`` (largest violation, in the solver's scaled rows) and, where the solver
        reports them, ``dual_infeasibility``, ``barrier_parameter`` (IPOPT, trust-constr),
        ``step_length`` (IPOPT), ``step_norm`` (IPOPT, sqpmethod), ``trust_radius`` (trust-constr).
        Empty when not recorded.
    x : ndarray (nx, N+1) or None
        The first-order states at the grid points (None for a model without them); between the
        points, :meth:`states` (the formulation's rule for them, :mod:`dynopt_lite.formulations.first_order`).
    refinement : Refinement or None
        The rounds of the mesh refinement that ended with this solution and why it stopped
        (:mod:`dynopt_lite.refine`); None for a single solve.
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
    x: np.ndarray | None = None
    refinement: object = None
    _verifications: dict = field(default_factory=dict, repr=False)

    @property
    def design_vector(self) -> np.ndarray:
        return np.array([self.design[name] for name in self.problem.design_names], dtype=float)

    def __call__(self, t):
        """Formulation-consistent interpolant: t -> (q, qd, qdd, u)."""
        return self.interpolant(t)

    def states(self, t) -> np.ndarray:
        """The first-order states x at the times ``t`` (nx, K), consistent with the formulation's rule."""
        if not self.problem.model.nx:
            raise ValueError(f"model {self.problem.model.name!r} has no first-order states")
        return self.interpolant.states(t)

    def worst_violations(self, count: int = 3) -> list[tuple[str, float, float | None]]:
        """The most violated constraint groups at the grid points: (name, amount, time), largest first;
        amounts at round-off level (:data:`dynopt_lite.feasibility.NEGLIGIBLE_VIOLATION`) left out."""
        from .feasibility import significant_violations

        items = sorted(significant_violations(self.violations).items(), key=lambda kv: -kv[1])
        return [(k, v, self.violation_times.get(k)) for k, v in items[:count]]

    def response(self) -> Response:
        """The solution at the grid points as a Response (what the problem's functions receive)."""
        params = self.problem.parameters(self.design_vector)
        return Response(self.t, self.q, self.qd, self.qdd, self.u, params, self.x)

    def growth_rate(self) -> float:
        """Largest real part of the eigenvalues of the linearized dynamics (forces held fixed) over
        the grid points, 1/s (:func:`dynopt_lite.simulation.growth_rates`); NaN when no point has a
        finite linearization (then ``verify`` replays in one window)."""
        rates = growth_rates(self.problem, self.design_vector, self.t, self.q, self.qd, self.u, self.x)
        finite = rates[np.isfinite(rates)]
        return float(finite.max()) if finite.size else math.nan

    def verify(
        self, samples_per_interval: int = 20, rtol: float = 1e-10, atol: float = 1e-12, window="auto"
    ) -> Verification:
        """Re-simulate the optimal design (and forces), check every constraint group between grid
        points, the boundary conditions and the cost (see :func:`check_design`), and judge them
        (``verified``, ``reason``); the result is cached on the Solution per set of arguments.

        ``samples_per_interval`` : int >= 1, check times per grid interval; ``rtol``, ``atol`` :
        finite positive tolerances of the integrator; ``window`` : ``"auto"`` (default), a number of
        seconds, or ``math.inf`` for one open-loop replay over [0, T]. Each window starts from the
        solution's grid state at its first point and ends at the farthest grid point at most
        ``window`` s later (at least one interval). ``"auto"`` takes
        :data:`~dynopt_lite.simulation.WINDOW_GROWTH` / lambda for the largest growth rate lambda
        along the solution (:meth:`growth_rate`), one replay when lambda T is below that."""
        samples_per_interval = check_int(
            "samples_per_interval (check times per grid interval)", samples_per_interval, 1
        )
        rtol = check_finite_scalar("rtol (relative tolerance of the re-simulation)", rtol, positive=True)
        atol = check_finite_scalar("atol (absolute tolerance of the re-simulation)", atol, positive=True)
        if isinstance(window, str):
            if window != "auto":
                raise ValueError(f"window must be 'auto', a number of seconds > 0 or math.inf; got {window!r}")
        elif isinstance(window, bool) or not isinstance(window, (int, float, np.integer, np.floating)):
            raise TypeError(
                f"window must be 'auto', a number of seconds > 0 or math.inf; got {type(window).__name__} {window!r}"
            )
        elif not (window > 0):
            raise ValueError(f"window must be 'auto', a number of seconds > 0 or math.inf; got {window!r}")
        key = (samples_per_interval, rtol, atol, window)
        if key not in self._verifications:
            problem = self.problem
            force = (lambda t: self.interpolant(t)[3]) if problem.model.nu else None
            bound = (
                self.z[self.stats["peak_index"]]
                if self.z is not None and self.stats.get("peak_index") is not None
                else self.cost
            )
            rate = None
            if window == "auto":
                rate = self.growth_rate()
                window = WINDOW_GROWTH / rate if rate * problem.horizon > WINDOW_GROWTH else math.inf
            trajectory = simulate_windows(
                problem,
                self.design_vector,
                force,
                self.t,
                self.q,
                self.qd,
                window_starts(self.t, float(window)),
                rtol=rtol,
                atol=atol,
                grid_x=self.x,
            )
            check = _check_trajectory(
                problem,
                self.design_vector,
                trajectory,
                peak_bound=float(bound),
                samples=(self.nodes - 1) * samples_per_interval + 1,
                solver_cost=self.cost,
                grid=(self.t, self.q, self.qd, self.x),
            )
            check.window, check.growth_rate = float(window), rate
            self._verifications[key] = check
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
    solver_cost: float | None = None,
) -> Verification:
    """Simulate a design with a tight-tolerance integrator, check every constraint group and judge
    the checks (:mod:`dynopt_lite.verdict`).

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
    solver_cost : float, optional
        The cost a solver reports for this design; given, the re-simulated cost is judged against it.

    Returns
    -------
    Verification
        The true peak of the min-max response and the worst violation of each group (SI), with the
        time it occurs, and the verdict on the limits, the boundary conditions and (with
        ``solver_cost``) the cost.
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
    if solver_cost is not None:
        solver_cost = check_finite_scalar("solver_cost (the cost the solver reports)", solver_cost)
    trajectory = simulate(problem, design, force=force, initial_state=initial_state, rtol=rtol, atol=atol)
    return _check_trajectory(problem, design, trajectory, peak_bound, samples, solver_cost)


def _check_trajectory(problem, design, trajectory, peak_bound, samples, solver_cost, grid=None) -> Verification:
    """The checks and the verdict of :func:`check_design` on a re-simulated ``trajectory``; with the
    solution's ``grid`` = (t, q, qd) and a trajectory in windows, the state defects at the window
    ends too (:func:`dynopt_lite.verdict.defect_miss`)."""
    times = np.linspace(0.0, problem.horizon, samples)
    q, qd, qdd, u = trajectory(times)
    x = trajectory.states(times) if problem.model.nx else None
    params = problem.parameters(design)
    response = Response(times, q, qd, qdd, u, params, x)
    violation, worst_time, misses = {}, {}, {}
    for pc in problem.path_constraints:
        values = np.atleast_2d(np.real(pc.fn(response)))
        lower = np.broadcast_to(pc.lower, (pc.size,)).astype(float)
        upper = np.broadcast_to(pc.upper, (pc.size,)).astype(float)
        # where the problem imposes it: without t = 0 and T for ends=False (the boundary groups check those)
        imposed = pc.imposed(times, problem.horizon)
        rows = _excess(values, lower[:, None], upper[:, None])[:, imposed]
        excess, at = rows.max(axis=0), times[imposed]
        violation[pc.name] = float(excess.max()) if excess.size else 0.0
        worst_time[pc.name] = float(at[int(np.argmax(excess))]) if excess.size else None
        if np.any(np.isfinite(lower) | np.isfinite(upper)):
            scales = verdict.limit_scales(lower, upper, values[:, imposed])
            misses[pc.name] = verdict.limit_miss(pc.name, rows, scales, at)
    for dc in problem.design_constraints:
        values = np.real(np.ravel(np.array(dc.fn(params), dtype=complex)))
        lower = np.broadcast_to(dc.lower, (dc.size,)).astype(float)
        upper = np.broadcast_to(dc.upper, (dc.size,)).astype(float)
        excess = _excess(values, lower, upper)
        violation[dc.name] = float(excess.max())
        worst_time[dc.name] = None
        if np.any(np.isfinite(lower) | np.isfinite(upper)):
            scales = verdict.limit_scales(lower, upper, values[:, None])
            misses[dc.name] = verdict.limit_miss(dc.name, excess[:, None], scales)
    if problem.model.nx:
        lower, upper = problem.state_bounds
        excess = _excess(x, lower[:, None], upper[:, None])
        violation["state_bounds"] = float(excess.max())
        worst_time["state_bounds"] = float(times[int(np.argmax(excess.max(axis=0)))])
        if np.any(np.isfinite(lower) | np.isfinite(upper)):
            scales = verdict.limit_scales(lower, upper, x)
            misses["state_bounds"] = verdict.limit_miss("state_bounds", excess, scales, times)
    scales = verdict.state_scales(problem.model, q, qd, x)
    ends = [None, None] if x is None else [x[:, 0], x[:, -1]]
    start, end = (q[:, 0], qd[:, 0], ends[0]), (q[:, -1], qd[:, -1], ends[1])
    for bc in problem.all_boundary_conditions:
        values = np.real(np.ravel(bc.evaluate(start, end, params)))
        excess = _excess(values, bc.lower, bc.upper)
        violation[bc.name] = float(excess.max())
        worst_time[bc.name] = None
        bc_scales = verdict.boundary_scales(bc, start, end, params, scales)
        misses[bc.name] = verdict.boundary_miss(bc.name, excess, bc_scales)
    peak, simulated_cost = None, None
    if problem.cost is not None and problem.cost.peak is not None:
        r = np.abs(np.real(np.ravel(problem.cost.peak(response))))
        peak = float(r.max())
        violation[problem.cost.peak_name] = max(0.0, peak - peak_bound) if peak_bound is not None else 0.0
        worst_time[problem.cost.peak_name] = float(times[int(np.argmax(r))])
    if problem.cost is not None and solver_cost is not None:
        simulated_cost = _simulated_cost(problem.cost, response, peak)
        misses["cost"] = verdict.cost_miss(simulated_cost, solver_cost)
    segments = getattr(trajectory, "segments", None)
    if grid is not None and segments is not None:
        misses["state_defect"] = _window_defects(problem, segments, grid, scales)
    verified, reason = verdict.judge(list(misses.values()))
    return Verification(peak, violation, worst_time, trajectory, times, verified, reason, misses, simulated_cost)


def _window_defects(problem, segments, grid, scales):
    """The state defect at the ends of the re-simulation windows (see :mod:`dynopt_lite.verdict`)."""
    t, q, qd, x = grid
    ends = np.array([segment.t_end for segment in segments])
    index = np.searchsorted(t, ends - 1e-12 * problem.horizon)
    nx = problem.model.nx

    def end_state(segment):
        at = np.array([segment.t_end])
        return np.vstack(list(segment(at)[:2]) + ([segment.states(at)] if nx else []))

    simulated = np.hstack([end_state(segment) for segment in segments])
    names = problem.model.coordinate_names
    labels = list(names) + [f"d{name}/dt" for name in names] + list(problem.model.state_names)
    grid_states = np.vstack([q[:, index], qd[:, index]] + ([x[:, index]] if nx else []))
    return verdict.defect_miss(ends, simulated, grid_states, scales, labels)


def _simulated_cost(cost, response: Response, peak: float | None) -> float:
    """The cost of a re-simulated motion: the integral by the trapezoidal rule on the check times, the
    terminal term at the last one, the peak over them, the time term w T at the last time."""
    total = cost.time * float(response.t[-1])
    if cost.integral is not None:
        values = np.real(np.ravel(np.asarray(cost.integral(response), dtype=complex)))
        total += float(np.trapezoid(values, response.t))
    if cost.terminal is not None:
        end = cost.terminal(response.q[:, -1], response.qd[:, -1], response.p)
        total += float(np.real(np.ravel(np.asarray(end, dtype=complex))).sum())
    if peak is not None:
        total += peak
    return total
