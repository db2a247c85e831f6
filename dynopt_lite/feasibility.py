"""The verdict on a solver's answer, shared by every formulation: worst violation of each constraint
group at the grid points (SI units, with the time it occurs), feasibility judged in the units the
solver saw, and the message that names the worst groups when a solve fails."""

from __future__ import annotations

import numpy as np

#: allowed scaled violation, relative to max(1, |scaled bound|)
FEASIBILITY_TOLERANCE = 1e-6
#: violations (SI units of the group) at or below this are round-off (e.g. on an initial-state row)
#: and are left out of failure messages (and of :func:`dynopt_lite.compare.diagnostics_entry`)
NEGLIGIBLE_VIOLATION = 1e-9
#: statuses of a solve stopped by a limit (IPOPT, sqpmethod, trust-constr, SLSQP in both paths) and
#: the limit's name
LIMIT_STATUSES = {
    "Maximum_Iterations_Exceeded": "iteration limit",
    "iteration_limit": "iteration limit",
    "slsqp_status_9": "iteration limit",
    "Maximum_WallTime_Exceeded": "wall-time limit",
    "Maximum_CpuTime_Exceeded": "CPU-time limit",
    "time_limit": "wall-time limit",
}


def grid_violations(groups, lower, upper, g) -> tuple[dict, dict]:
    """Worst violation (SI) of each group and the time of its worst row (None: untimed group)."""
    excess = np.maximum(np.maximum(lower - g, g - upper), 0.0)
    amounts, times = {}, {}
    for group in groups:
        part = excess[group.slice]
        amounts[group.name] = float(part.max()) if part.size else 0.0
        times[group.name] = float(group.times[int(np.argmax(part))]) if group.times is not None and part.size else None
    return amounts, times


def is_feasible(lower, upper, g, row_scale) -> bool:
    """True when every row meets its bounds in the units the solver saw.

    Rows are scaled by ``row_scale`` (1 without scaling), so that rows with large natural scales
    (1/h^2 in collocated equations of motion) are not held to a tighter standard than the solver's own
    tolerance; the allowance is relative to the scaled bound's size, as IPOPT relaxes bounds by
    1e-8 |bound|.
    """
    scaled_excess = np.maximum(np.maximum(lower - g, g - upper), 0.0) * row_scale
    bound_size = np.maximum(1.0, np.nan_to_num(np.maximum(np.abs(lower), np.abs(upper)) * row_scale, posinf=1.0))
    return bool(np.all(scaled_excess <= FEASIBILITY_TOLERANCE * bound_size))


def significant_violations(amounts: dict) -> dict:
    """The groups of ``amounts`` violated by more than round-off (:data:`NEGLIGIBLE_VIOLATION`)."""
    return {name: amount for name, amount in amounts.items() if amount > NEGLIGIBLE_VIOLATION}


def verdict(raw, amounts: dict, times: dict, feasible: bool) -> tuple[bool, str, str]:
    """(success, status, message) from the solver's answer and the grid check.

    A failed solve's message names its three worst-violated groups, leaving out round-off
    (:data:`NEGLIGIBLE_VIOLATION`) unless the grid check failed on such amounts alone (rows with
    large scales); with no group violated it says so, and which limit stopped the solver, if any.
    """
    success = bool(raw.success) and feasible
    status, message = raw.status, raw.message
    if raw.success and not success:
        status = "infeasible_at_grid"
    if not success:
        violated = significant_violations(amounts)
        if not violated and not feasible:
            violated = {name: amount for name, amount in amounts.items() if amount > 0}
        bad = sorted(((v, k) for k, v in violated.items()), reverse=True)[:3]
        if bad:
            message += "; worst violated groups: " + ", ".join(
                f"{k} by {v:.3g}" + (f" at t = {times[k]:.4g} s" if times[k] is not None else "") for v, k in bad
            )
        else:
            separator = ": " if message == status else "; "
            limit = LIMIT_STATUSES.get(raw.status)
            message += separator + (
                f"{limit} reached; no constraint group violated at the grid (the cost may not be optimal)"
                if limit
                else "no constraint group violated at the grid"
            )
    return success, status, message
