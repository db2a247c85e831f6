"""One point of a study, as a Dask worker runs it, and the one function that makes its row.

:func:`solve_point` builds the point's problem, applies its start (:mod:`.starts`), solves it with
:func:`dynopt_lite.solve` and returns ``{"row", "solution", "carry"}``: the row (:func:`study_row`),
the Solution as the bytes of its ``.npz`` file (:func:`dynopt_lite.io.save_solution`; None when the
solve raised) and the solution the next point of a continuation chain starts from (this point's
when it succeeded, else the one it was given). A continuation point given a predecessor's solution
starts from it (:func:`dynopt_lite.solve` with ``initial_guess=`` that Solution: its trajectory,
design and, with IPOPT, a small initial barrier parameter); when that warm solve fails, the point is
solved again from its own cold start. Whatever a point's solve raises becomes a failed row with the
exception as its message, never a failed study.

:func:`study_row` is the single place where a study depends on the comparison harness's row type
(:meth:`dynopt_lite.rows.Row.from_solution` and :meth:`~dynopt_lite.rows.Row.from_error`); a study's
row is that row's JSON (:meth:`~dynopt_lite.rows.Row.to_json`) with the study's keys added:

    point, start, warm_start, chain, link,
    slopes: {parameter: dJ*/d parameter from the multipliers, or None},
    active_set: the active constraint groups and their number of arcs (:func:`active_set`).

A slope from the multipliers is the sensitivity of the optimum to the constraint bounds: with the
Lagrangian L = J + sum_i mu_i g_i of :mod:`dynopt_lite.multipliers`, moving the active bound b_i of
row i moves the optimal cost by dJ* = -mu_i db_i, so

    dJ*/dp = - sum_i mu_i db_i/dp - sum_j nu_j d(variable bound j)/dp,

each row taking the derivative of the bound it is active at (upper for mu > 0, lower for mu < 0).
db/dp comes from the transcriptions at p and p + dp; a parameter that changes anything but bounds
(a speed that changes the horizon, say) has no multiplier slope (None), and so has the conventional
formulation, which has no transcription with constraint rows per grid point.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import compare
from ..examples import get_example
from ..formulations import formulation_entry
from ..rows import Row
from ..solvers.registry import solver_class
from .grid import Point
from .starts import perturbed_start

#: An arc of a constraint group is active when its weight (:func:`active_set`) exceeds this fraction of |J*|.
ACTIVE_WEIGHT = 1e-4

__all__ = ["ACTIVE_WEIGHT", "solve_point", "study_row", "multiplier_slope", "active_set"]


def study_row(point: Point, solution=None, error: BaseException | None = None, verify: bool = True, **study) -> dict:
    """The row of a study's point: the harness's row of ``solution`` (or of the exception ``error``)
    with the point's parameters and the study's keys (module docstring) added."""
    if solution is not None:
        row = Row.from_solution(solution, point.problem, verify=verify, parameters=point.parameters).to_json()
    else:
        row = Row.from_error(
            error, point.problem, point.formulation, point.backend, point.solver, point.nodes, point.parameters
        ).to_json()
    slopes = {name: None for name in point.parameters}
    active = None
    if solution is not None and solution.multipliers:
        active = active_set(solution)
        for name in point.parameters:
            slopes[name] = multiplier_slope(point, solution, name)
    row.update(
        point=point.index,
        start=dict(point.start),
        chain=point.chain,
        link=point.link,
        slopes=slopes,
        active_set=active,
        **study,
    )
    return row


def _bound_scale(lower, upper) -> float:
    """The size of a group's bounds (the largest finite |bound|), 1 when every bound is 0 or infinite."""
    values = np.abs(
        np.concatenate([np.ravel(np.asarray(lower, dtype=float)), np.ravel(np.asarray(upper, dtype=float))])
    )
    values = values[np.isfinite(values) & (values > 0)]
    return float(values.max()) if values.size else 1.0


def _group_scales(solution) -> dict:
    """Bound size of every inequality group and bound block of the solution's problem (cost units
    for the min-max group, whose multipliers sum to 1)."""
    problem = solution.problem
    scales = {
        g.name: _bound_scale(g.lower, g.upper)
        for g in [*problem.path_constraints, *problem.design_constraints, *problem.boundary_conditions]
        if not np.all(np.asarray(g.lower, dtype=float) == np.asarray(g.upper, dtype=float))
    }
    if problem.design:
        scales["bounds:design"] = _bound_scale([d.lower for d in problem.design], [d.upper for d in problem.design])
    if problem.model.nu and problem.force_bounds is not None:
        scales["bounds:u"] = _bound_scale(*problem.force_bounds)
    if getattr(problem.cost, "peak", None) is not None:
        scales[problem.cost.peak_name] = max(abs(float(solution.cost or 0.0)), 1e-300)
    return scales


def active_set(solution) -> list[str]:
    """The active set of an optimum by constraint arc: ``"group xK"`` for every inequality group (and
    bound block) active on K separate stretches of the grid (rows at most one grid point apart are one
    stretch). A stretch counts when its weight, the sum of |mu| over its rows times the size of the
    group's bounds (about the change of J* if those bounds were relaxed fully), exceeds
    :data:`ACTIVE_WEIGHT` |J*|, so that the interior-point method's near-zero multipliers of inactive rows
    do not count. Two optima with the same active set have the same groups active over the same
    number of arcs, the condition under which J* is smooth in a bound between them; which grid points
    an arc covers may move."""
    scales = _group_scales(solution)
    threshold = ACTIVE_WEIGHT * max(abs(float(solution.cost or 0.0)), 1e-12)
    out = []
    for name, mu in solution.multipliers.items():
        if name not in scales:
            continue
        mu = np.abs(np.asarray(mu, dtype=float).ravel())
        rows = np.flatnonzero(mu * scales[name] > threshold * 1e-3)
        if rows.size == 0:
            continue
        per_node = max(1, mu.size // int(solution.nodes))
        arcs = np.split(rows, np.flatnonzero(np.diff(rows) > 2 * per_node) + 1)
        count = sum(float(np.sum(mu[arc])) * scales[name] > threshold for arc in arcs)
        if count:
            out.append(f"{name} x{count}")
    return sorted(out)


def _bounds(point: Point, parameters: Mapping, formulation_options: Mapping):
    from ..api import transcribe

    problem = get_example(point.problem).build(**parameters)
    transcription = transcribe(problem, point.formulation, point.nodes, **dict(formulation_options))
    return transcription


def multiplier_slope(point: Point, solution, name: str, relative_step: float = 1e-6) -> float | None:
    """dJ*/d ``name`` at the solution from its multipliers (module docstring), or None when the
    parameter moves more than bounds or the formulation has no per-row multipliers."""
    if not formulation_entry(point.formulation).simultaneous or solution.z is None:
        return None
    value = float(point.parameters[name])
    step = relative_step * max(1.0, abs(value))
    options = solution.formulation_options or {}
    here = _bounds(point, point.parameters, options)
    there = _bounds(point, {**point.parameters, name: value + step}, options)
    z = np.asarray(solution.z, dtype=float)
    (f_here, g_here), (f_there, g_there) = here.evaluate(z), there.evaluate(z)
    same = np.allclose(np.real(np.sum(f_here)), np.real(np.sum(f_there)), rtol=1e-12, atol=0.0) and np.allclose(
        np.real(g_here), np.real(g_there), rtol=1e-12, atol=1e-14
    )
    if not same:
        return None

    def rate(a, b):
        with np.errstate(invalid="ignore"):
            d = (np.asarray(b, dtype=float) - np.asarray(a, dtype=float)) / step
        return np.where(np.isfinite(d), d, 0.0)

    (lbg, ubg), (lbg2, ubg2) = here.constraint_bounds(), there.constraint_bounds()
    d_lower, d_upper = rate(lbg, lbg2), rate(ubg, ubg2)
    slope = 0.0
    for group in here.groups:
        mu = np.asarray(solution.multipliers.get(group.name, ()), dtype=float)
        if mu.size == 0:
            continue
        rows = group.slice
        slope -= float(np.sum(np.where(mu > 0, mu * d_upper[rows], mu * d_lower[rows])))
    z_lower, z_upper = rate(here.layout.lower(), there.layout.lower()), rate(here.layout.upper(), there.layout.upper())
    for block_name, block in here.layout.blocks.items():
        nu = np.asarray(solution.multipliers.get("bounds:" + block_name, ()), dtype=float)
        if nu.size == 0:
            continue
        slope -= float(np.sum(np.where(nu > 0, nu * z_upper[block.slice], nu * z_lower[block.slice])))
    return slope


def _to_bytes(solution) -> bytes:
    from ..io import save_solution

    with tempfile.TemporaryDirectory(prefix="dynopt-lite-point-") as folder:
        return save_solution(solution, Path(folder) / "solution.npz").read_bytes()


def solution_from_bytes(data: bytes, problem):
    """The Solution stored in ``data`` (the bytes of a ``.npz`` of :func:`dynopt_lite.io.save_solution`)."""
    from ..io import load_solution

    with tempfile.TemporaryDirectory(prefix="dynopt-lite-point-") as folder:
        path = Path(folder) / "solution.npz"
        path.write_bytes(data)
        return load_solution(path, problem)


def point_problem(point: Point):
    """The problem of a point (its parameters and its start's design), and its initial guess (None:
    :func:`dynopt_lite.solve`'s default)."""
    example = get_example(point.problem)
    problem = example.build(**point.parameters)
    guess = None
    if example.initial_guess is not None and formulation_entry(point.formulation).takes_trajectory(problem):
        guess = example.initial_guess(problem)
    return perturbed_start(problem, guess, point.start)


def warm_start(problem, previous) -> dict:
    """The keywords of :func:`dynopt_lite.solve` that start ``problem`` from the Solution ``previous``.

    On the same horizon: ``initial_guess=previous``. On another horizon (a speed that changes the
    step time) the previous motion is stretched to the new horizon, t -> previous(t T_old / T_new),
    its velocities and accelerations scaled by T_old / T_new and its square, the design kept, and
    the solver started with its own warm-start options (:attr:`dynopt_lite.solvers.base.Solver.warm_start_options`:
    IPOPT's small barrier parameter)."""

    old, new = float(previous.problem.horizon), float(problem.horizon)
    takes_trajectory = formulation_entry(previous.formulation).takes_trajectory(problem)
    if np.isclose(old, new, rtol=1e-12, atol=0.0) or not takes_trajectory:
        return {"initial_guess": previous}
    ratio = old / new

    def stretched(t):
        q, qd, qdd, u = previous.interpolant(np.atleast_1d(np.asarray(t, dtype=float)) * ratio)
        return q, qd * ratio, qdd * ratio**2, u

    extra = dict(solver_class(previous.solver, previous.backend).warm_start_options) if previous.success else {}
    return {"initial_guess": stretched, **extra}


def solve_point(point: Mapping, options: Mapping | None = None, verify: bool = True, carry=None) -> dict:
    """Solve one point (a :class:`Point` as a dict); ``carry``: the predecessor's result (or the
    :func:`chain_carry` of its solution) in a continuation chain. Returns ``{"row", "solution", "carry"}``."""
    from ..api import solve

    point = Point(**point)
    if isinstance(carry, Mapping) and "row" in carry:  # the predecessor's whole result
        carry = carry["carry"]
    try:
        key = compare.row_key(
            point.problem, point.parameters, point.nodes, point.formulation, point.backend, point.solver, options
        )
        problem, guess = point_problem(point)
        settings = dict(
            nodes=point.nodes,
            backend=point.backend,
            solver=point.solver,
            formulation_options=key["formulation_options"] or None,
            **key["options"],
        )
        solution, how = None, "cold"
        if carry is not None:
            # the predecessor's Solution on its own problem (its horizon and parameters), so that
            # warm_start sees both horizons
            previous_problem = get_example(point.problem).build(**carry["parameters"])
            warm = warm_start(problem, solution_from_bytes(carry["solution"], previous_problem))
            solution = solve(problem, point.formulation, **{**warm, **settings})
            how = "warm"
            if not solution.success:
                how = f"cold (the warm start ended {solution.status})"
                solution = None
        if solution is None:
            solution = solve(
                problem, point.formulation, initial_guess="simulation" if guess is None else guess, **settings
            )
        row = study_row(point, solution, verify=verify, warm_start=how)
    except Exception as err:  # noqa: BLE001 - one failed point must not lose the study
        return {"row": study_row(point, error=err, verify=verify, warm_start=None), "solution": None, "carry": carry}
    data = _to_bytes(solution)
    return {"row": row, "solution": data, "carry": chain_carry(data, point.parameters) if solution.success else carry}


def chain_carry(data: bytes, parameters: Mapping) -> dict:
    """What a continuation chain hands to its next point: the bytes of a successful Solution and
    the parameters of the problem it solved (the next point loads it on that problem)."""
    return {"solution": data, "parameters": dict(parameters)}
