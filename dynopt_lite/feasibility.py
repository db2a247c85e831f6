"""The verdict on a solver's answer, shared by every formulation: worst violation of each constraint
group at the grid points (SI units, with the time it occurs), feasibility judged in the units the
solver saw, and the message that names the worst groups when a solve fails."""
from __future__ import annotations

import numpy as np

#: allowed scaled violation, relative to max(1, |scaled bound|)
FEASIBILITY_TOLERANCE = 1e-6


def grid_violations(groups, lower, upper, g) -> tuple[dict, dict]:
    """Worst violation (SI) of each group and the time of its worst row (None: untimed group)."""
    excess = np.maximum(np.maximum(lower - g, g - upper), 0.0)
    amounts, times = {}, {}
    for group in groups:
        part = excess[group.slice]
        amounts[group.name] = float(part.max()) if part.size else 0.0
        times[group.name] = (float(group.times[int(np.argmax(part))])
                             if group.times is not None and part.size else None)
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


def verdict(raw, amounts: dict, times: dict, feasible: bool) -> tuple[bool, str, str]:
    """(success, status, message) from the solver's answer and the grid check."""
    success = bool(raw.success) and feasible
    status, message = raw.status, raw.message
    if raw.success and not success:
        status = "infeasible_at_grid"
    if not success:
        bad = sorted(((v, k) for k, v in amounts.items() if v > 0), reverse=True)[:3]
        if bad:
            message += "; worst violated groups: " + ", ".join(
                f"{k} by {v:.3g}" + (f" at t = {times[k]:.4g} s" if times[k] is not None else "")
                for v, k in bad)
    return success, status, message
