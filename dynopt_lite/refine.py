"""Mesh refinement: split the intervals whose error estimate exceeds a tolerance and solve again.

One round of :func:`refine` takes a Solution on the grid t_0 < ... < t_N and measures each interval k
by e_k, the larger of

* the largest relative local error of the dynamics over the state rows
  (:meth:`dynopt_lite.Solution.error_estimate`,
  :attr:`dynopt_lite.error_estimate.ErrorEstimate.per_interval`: Betts' relative local error), and
* the largest relative violation of the point-wise constraints and of a peak cost's bound between the
  grid points (:func:`path_violation`): the formulations impose them at the grid points only, and
  between them the interpolant may cross a limit or peak above the cost. This is what a state
  constraint's junction shows (Bryson-Denham: with HS the solution satisfies its dynamics exactly,
  along the interpolant, with its own forces, and the cost's error is the constraint's between the
  nodes) and what a min-max cost's peak between the nodes shows (the suspension);

both dimensionless. The method of order p at the nodes has a local error of order p + 1 per
interval, e_k ~ C h_k^(p+1), so splitting interval k into M equal parts divides its error by about
M^(p+1). The excess of a smooth peak between the grid points over its sampled values falls as h^2
whatever the method (``SAMPLING_ORDER``), so the constraint measure splits at that order; between the
points it is evaluated with the acceleration the dynamics give the interpolated state, since a
low-degree interpolant of the nodal accelerations (TR's is linear) never peaks between the nodes. The
rule (Betts, Practical Methods for Optimal Control, ch. 4, in a simpler form without his integer
program over the whole mesh):

* split: every interval with e_k > tol into M_k = ceil((e_k / (SAFETY tol))^(1/(r+1))) equal parts,
  r the order of the measure that exceeds it (p for the local error, 1 for the constraint measure),
  at least 2 and at most :data:`MAX_SPLIT` per round (SAFETY = 1/2 aims each part at half the
  tolerance, so that one round usually suffices where the estimate follows its order);
* resolve: every interval wider than the widest allowed, the formulation's
  ``resolution_limit / omega_max`` (the rule of :mod:`dynopt_lite.gridcheck`; without a fastest mode,
  the widest interval of the starting grid), into as many parts as meet it;
* merge: every run of neighbouring intervals that are left whole and far below the tolerance is
  re-gridded evenly with the fewest intervals whose predicted errors, each interval's measures grown
  by their orders to the new width, stay below MERGE_MARGIN tol (a tenth), and no wider than the widest
  allowed (so a run of intervals narrower than the widest allowed, but too many to pair, still thins);
* after a failed solve (an under-resolved starting grid can make the problem infeasible), whose
  estimate is not trusted: every interval in two, and resolve.

The problem is solved again on the new grid (without repeating the starting grid's warning that its
widest interval under-resolves the model's fastest mode: the rounds' grids resolve it), warm-started
from the last successful Solution (its formulation-consistent interpolant evaluated on the new grid,
and its design; see :mod:`dynopt_lite.guesses`), until every interval meets the tolerance (status
``"converged"``) or a limit stops it: ``"max_rounds"`` (the rounds solved), ``"max_nodes"`` (the next
grid would exceed ``max_nodes`` points; that grid is not solved), ``"solve_failed"`` (a limit reached
while the last round's solve did not succeed; its Solution is the result). A limit is a status of the
:class:`Refinement`, never an exception.

Every round is recorded (:class:`Round`): nodes, the largest estimate, the cost, the solver's
iterations and the round's time (build, solve and estimate, s). The tolerance bounds the local error
of the dynamics along the solution: the accuracy of the cost is also limited by point-wise constraints
sampled at the grid points (O(h^2) near a constraint's junction, whatever the method), which the
refinement improves only where it adds points.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from .formulations import formulation_entry
from .results import Solution
from .validation import check_finite_scalar, check_int

#: the most parts one interval is split into per round
MAX_SPLIT = 8
#: each part of a split interval aims at SAFETY times the tolerance
SAFETY = 0.5
#: two intervals merge when their predicted merged error is below MERGE_MARGIN times the tolerance
MERGE_MARGIN = 0.1
#: the order whose local error h^(SAMPLING_ORDER + 1) the sampled measure follows: a smooth peak
#: between grid points exceeds its sampled values by O(h^2), whatever the method
SAMPLING_ORDER = 1
#: equally spaced interior points per interval at which :func:`path_violation` evaluates the constraints
VIOLATION_POINTS = 8
#: default limits of :func:`refine`
MAX_ROUNDS = 8
MAX_NODES = 20_000


@dataclass
class Round:
    """One round of refinement: the grid solved and what its solve and estimate gave."""

    nodes: int
    max_estimate: float
    cost: float
    iterations: int | None
    time_s: float
    success: bool

    def to_json(self) -> dict:
        return {key: (None if isinstance(v, float) and not math.isfinite(v) else v) for key, v in asdict(self).items()}


@dataclass
class Refinement:
    """The rounds of a refinement and why it stopped (see the module docstring).

    Attributes
    ----------
    tolerance : float
        The largest relative local error allowed per interval.
    status : str
        ``"converged"``, ``"max_rounds"``, ``"max_nodes"`` or ``"solve_failed"``.
    rounds : list of Round
        Round 0 is the starting solution.
    """

    tolerance: float
    status: str
    rounds: list = field(default_factory=list)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def total_time_s(self) -> float:
        """Time of all rounds (build, solve and estimate), s."""
        return float(sum(r.time_s for r in self.rounds))

    def to_json(self) -> dict:
        return {
            "tolerance": self.tolerance,
            "status": self.status,
            "total_time_s": self.total_time_s,
            "rounds": [r.to_json() for r in self.rounds],
        }


def split_counts(estimate: np.ndarray, tolerance: float, order: int) -> np.ndarray:
    """Parts each interval is split into (1: kept) by the rule of the module docstring: an estimate
    that falls as h^(order + 1) per interval."""
    estimate = np.asarray(estimate, dtype=float)
    with np.errstate(divide="ignore"):
        wanted = np.ceil((estimate / (SAFETY * tolerance)) ** (1.0 / (order + 1)))
    parts = np.where(estimate > tolerance, np.clip(wanted, 2, MAX_SPLIT), 1)
    return parts.astype(int)


def next_grid(
    t: np.ndarray,
    estimate: np.ndarray,
    tolerance: float,
    order: int,
    widest: float,
    failed: bool = False,
    sampled: np.ndarray | None = None,
) -> np.ndarray:
    """The node times of the next round.

    Intervals are split by :func:`split_counts`: by the method's ``order`` for the local error
    ``estimate``, and at order 1 (an excess falling as h^2, :data:`SAMPLING_ORDER`) for the
    ``sampled`` measure of the point-wise constraints and the peak cost between the grid points
    (:func:`path_violation`), whatever the method; every interval in two after a ``failed`` solve,
    whose estimates are not trusted. Any interval wider than ``widest`` (s) is split to meet it.
    Every run of neighbouring whole intervals far below the tolerance (each interval's predicted
    error, grown by the order from its width to the run's new width, below MERGE_MARGIN tol) is
    re-gridded evenly with the fewest intervals that keep that prediction and are no wider than
    ``widest``; a run of equal intervals already at ``widest`` is kept.
    """
    t = np.asarray(t, dtype=float)
    h = np.diff(t)
    estimate = np.asarray(estimate, dtype=float)
    sampled = np.zeros_like(h) if sampled is None else np.asarray(sampled, dtype=float)
    if failed:
        parts = np.full(h.size, 2)
    else:
        parts = np.maximum(split_counts(estimate, tolerance, order), split_counts(sampled, tolerance, SAMPLING_ORDER))
    parts = np.maximum(parts, np.ceil(h / widest * (1 - 1e-12)).astype(int))
    # the widest width each interval may grow to while its predicted error stays below the margin
    with np.errstate(divide="ignore"):
        growth = np.minimum(
            (MERGE_MARGIN * tolerance / estimate) ** (1.0 / (order + 1)),
            (MERGE_MARGIN * tolerance / sampled) ** (1.0 / (SAMPLING_ORDER + 1)),
        )
    mergeable = (parts == 1) & (growth >= 2.0) & (not failed)
    nodes, k, N = [t[0]], 0, t.size - 1
    while k < N:
        end = k
        while end < N and mergeable[end]:
            end += 1
        if end - k >= 2:
            length = t[end] - t[k]
            width = min(widest, float(np.min(h[k:end] * growth[k:end])))
            count = max(1, int(np.ceil(length / width * (1 - 1e-12))))
            if count < end - k:
                nodes.extend(t[k] + length * np.arange(1, count + 1) / count)
            else:
                nodes.extend(t[k + 1 : end + 1])
            nodes[-1] = t[end]
            k = end
            continue
        nodes.extend(t[k] + (t[k + 1] - t[k]) * np.arange(1, parts[k] + 1) / parts[k])
        k += 1
    nodes = np.array(nodes)
    nodes[-1] = t[-1]
    return nodes


def widest_interval(solution: Solution) -> float:
    """The widest interval a round may have, s: the formulation's resolution limit of the model's
    fastest mode, ``resolution_limit / omega_max`` (:func:`dynopt_lite.gridcheck.fastest_mode`), or
    without one the widest interval of the starting grid."""
    from .gridcheck import fastest_mode

    mode = fastest_mode(solution.problem)
    if mode is None:
        return float(np.max(np.diff(solution.t)))
    return formulation_entry(solution.formulation).resolution_limit / mode[0]


def path_violation(solution: Solution, points: int = VIOLATION_POINTS) -> np.ndarray:
    """The largest relative violation of the problem's point-wise constraints inside each interval, (N,).

    The constraints are evaluated along the solution's interpolant at ``points`` equally spaced
    interior points of every interval; row i of a group is measured against its scale, the largest of
    its finite bounds' magnitudes and of its values at the grid points. A peak cost's bound
    |r(t)| <= beta is one of them, beta its largest value at the grid points (the bound the solve
    imposes there) and the scale. Dimensionless; zeros without point-wise constraints or peak cost.
    """
    from .problem import Response

    problem = solution.problem
    t = np.asarray(solution.t, dtype=float)
    h, N = np.diff(t), t.size - 1
    worst = np.zeros(N)
    if not problem.path_constraints and (problem.cost is None or problem.cost.peak is None):
        return worst
    p = problem.parameters(solution.design_vector)
    s = np.arange(1, points + 1) / (points + 1)
    tq = (t[:-1, None] + h[:, None] * s[None, :]).ravel()
    q, qd, _, u = (np.real(np.asarray(v)) if v is not None else None for v in solution.interpolant(tq))
    # the acceleration the model gives the interpolated state: a low-degree interpolant of the nodal
    # accelerations (TR's is linear) never peaks between the nodes, the dynamics do
    x = np.real(np.asarray(solution.states(tq))) if problem.model.nx else None
    acceleration = np.real(np.asarray(problem.model.solve_accelerations(tq, q, qd, u, p, x)))
    inside = Response(tq, q, qd, acceleration, u, p, x)
    at_nodes = Response(t, solution.q, solution.qd, solution.qdd, solution.u, p, solution.x)
    for pc in problem.path_constraints:
        values, nodal = (np.atleast_2d(np.real(np.asarray(pc.fn(r), dtype=complex))) for r in (inside, at_nodes))
        lower = np.broadcast_to(np.asarray(pc.lower, dtype=float), (values.shape[0],))[:, None]
        upper = np.broadcast_to(np.asarray(pc.upper, dtype=float), (values.shape[0],))[:, None]
        bounds = np.where(np.isfinite(np.hstack([lower, upper])), np.abs(np.hstack([lower, upper])), 0.0)
        scale = np.maximum(bounds.max(axis=1), np.abs(nodal).max(axis=1))
        scale = np.where(scale > 0, scale, 1.0)[:, None]
        excess = np.maximum(np.maximum(lower - values, values - upper), 0.0) / scale
        worst = np.maximum(worst, excess.reshape(-1, N, points).max(axis=(0, 2)))
    if problem.cost is not None and problem.cost.peak is not None:
        values, nodal = (np.atleast_2d(np.abs(np.real(problem.cost.peak(r)))) for r in (inside, at_nodes))
        bound = max(float(nodal.max()), np.finfo(float).tiny)
        worst = np.maximum(worst, (np.maximum(values - bound, 0.0) / bound).reshape(-1, N, points).max(axis=(0, 2)))
    return worst


def _round(solution: Solution, elapsed: float) -> tuple[Round, tuple[np.ndarray, np.ndarray]]:
    start = time.perf_counter()
    local, sampled = solution.error_estimate().per_interval, path_violation(solution)
    per_interval = np.maximum(local, sampled)
    elapsed += time.perf_counter() - start
    iterations = solution.stats.get("iterations")
    record = Round(
        nodes=int(solution.nodes),
        max_estimate=float(np.max(per_interval)),
        cost=float(solution.cost),
        iterations=int(iterations) if iterations is not None else None,
        time_s=float(elapsed),
        success=bool(solution.success),
    )
    return record, (local, sampled)


def refine(
    solution: Solution,
    tolerance: float,
    max_rounds: int = MAX_ROUNDS,
    max_nodes: int = MAX_NODES,
    initial_guess="simulation",
    **options,
) -> Solution:
    """Refine the grid of ``solution`` until every interval's error estimate meets ``tolerance``.

    Parameters
    ----------
    solution : Solution
        The starting solve (round 0), on any grid; its formulation, backend, solver and formulation
        options are kept.
    tolerance : float
        The largest relative local error allowed per interval (> 0, dimensionless; see
        :attr:`dynopt_lite.error_estimate.ErrorEstimate.per_interval`).
    max_rounds : int
        Re-solves at most (>= 1).
    max_nodes : int
        Grid points at most (>= 3).
    initial_guess
        What starts a round while no round has succeeded (as :func:`dynopt_lite.solve` takes it);
        afterwards every round starts from the last successful one.
    **options
        Passed to every :func:`dynopt_lite.solve` of a round (solver options, ``scaling``, ``verbose``).

    Returns
    -------
    Solution
        The last round's, with ``refinement`` (:class:`Refinement`: the rounds and the status).
    """
    from .api import solve

    if not isinstance(solution, Solution):
        raise TypeError(f"refine: solution must be a dynopt_lite Solution; got {type(solution).__name__}")
    tolerance = check_finite_scalar("tolerance (mesh refinement's relative local error)", tolerance, positive=True)
    max_rounds = check_int("max_rounds (mesh refinement)", max_rounds, 1)
    max_nodes = check_int("max_nodes (mesh refinement)", max_nodes, 3)
    order = formulation_entry(solution.formulation).order
    widest = widest_interval(solution)
    stats = solution.stats
    first, per_interval = _round(solution, float(stats.get("wall_time_s") or 0) + float(stats.get("build_time_s") or 0))
    refinement = Refinement(tolerance, "max_rounds", [first])
    current, last_success = solution, (solution if solution.success else None)
    while True:
        if current.success and refinement.rounds[-1].max_estimate <= tolerance:
            refinement.status = "converged"
            break
        if len(refinement.rounds) - 1 >= max_rounds:
            refinement.status = "max_rounds" if current.success else "solve_failed"
            break
        local, sampled = per_interval
        grid = next_grid(current.t, local, tolerance, order, widest, failed=not current.success, sampled=sampled)
        if grid.size > max_nodes:
            refinement.status = "max_nodes" if current.success else "solve_failed"
            break
        start = time.perf_counter()
        with warnings.catch_warnings():
            # the starting grid's solve has said it; the rounds' grids meet the resolution limit
            warnings.filterwarnings("ignore", message=".* is too coarse for the fastest mode", category=UserWarning)
            current = solve(
                current.problem,
                current.formulation,
                grid,
                current.backend,
                current.solver,
                initial_guess=last_success if last_success is not None else initial_guess,
                formulation_options=current.formulation_options or None,
                **options,
            )
        record, per_interval = _round(current, time.perf_counter() - start)
        refinement.rounds.append(record)
        if current.success:
            last_success = current
    current.refinement = refinement
    return current
