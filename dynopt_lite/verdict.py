"""The verdict on a re-simulation: does the motion that the optimal design and forces really produce
keep the problem's limits, reach its boundary conditions and cost what the solver says?

One rule judges every quantity: a *miss* (how far the re-simulation is outside the allowed set, SI)
is divided by a *scale* of that quantity, and the optimum is verified when no such fraction exceeds
:data:`VERIFICATION_TOLERANCE`. The scales are

* a path or design constraint row with a finite bound: the largest finite |bound| (its *limit*; a
  row bounded by zero, c >= 0 say, by the largest |c| along the re-simulation instead);
* the state: each coordinate against the largest travel (max - min along the re-simulation) of the
  coordinates that share its unit (the model's ``coordinate_units``; a model without them: each
  coordinate alone), each velocity likewise against the largest range of those velocities
  (:func:`state_scales`). So a coordinate that barely moves is measured against the motion of its
  kind, not against its own small range;
* a boundary-condition row e(q(0), qd(0), q(T), qd(T), b): the change of e when every state of its
  arguments moves by its scale, sum_i |de / dx_i| s_i over the initial and the final state
  (:func:`boundary_scales`; central differences); so the miss of a final position is measured
  against the travel of the coordinates, that of a final velocity against their speeds;
* the cost: the solver's cost J, against the cost of the re-simulated motion (integral by the
  trapezoidal rule on the check times, terminal term at the re-simulated end state, min-max peak
  over the check times);
* ``state_defect``, for a re-simulation in windows (an unstable motion, :mod:`dynopt_lite.simulation`):
  the re-simulated state at the end of each window against the solution's grid state there, each
  state against its scale. Each window starts from the grid, so this is where a grid too coarse for
  the dynamics shows.

A row whose scale is zero (it does not move with the motion and has no non-zero bound) is judged in
its own SI unit. :func:`judge` turns the misses into ``(verified, reason)``; the reason names the
quantities beyond the tolerance (constraint groups, boundary conditions and the state defect first,
largest first, then the cost; three at most, and how many more), by how much and when.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: A quantity is refuted by the re-simulation when its miss exceeds this fraction of its scale.
#: Chosen from the measured default-grid rows (benchmarks/README.md, "Verification tolerance"): well
#: above the worst of every formulation there, well below what an under-resolved grid gives.
VERIFICATION_TOLERANCE = 0.05


@dataclass(frozen=True)
class Miss:
    """How far the re-simulation misses one constraint group, boundary condition or the cost.

    Attributes
    ----------
    name : str
        The group's name (``"cost"`` for the cost).
    kind : str
        ``"limit"`` (path and design constraints), ``"boundary"``, ``"defect"`` or ``"cost"``.
    fraction : float
        The miss in units of its scale (the number the tolerance applies to).
    amount : float
        The miss itself, SI (for the cost: re-simulated minus solver's cost).
    scale : float
        The scale it is measured against, SI (see the module docstring).
    time : float or None
        When the worst miss occurs, s (None for boundary conditions, design constraints, the cost).
    row : int, str or None
        The worst row of a group of several rows (for ``state_defect`` the state's name).
    simulated, claimed : float or None
        For the cost: the re-simulated and the solver's cost.
    """

    name: str
    kind: str
    fraction: float
    amount: float
    scale: float
    time: float | None = None
    row: int | str | None = None
    simulated: float | None = None
    claimed: float | None = None

    def describe(self) -> str:
        """One phrase: which quantity, by how much of its scale, when."""
        pct = f"{100 * self.fraction:.3g} %"
        if self.kind == "cost":
            side = "above" if self.amount > 0 else "below"
            return f"cost: the re-simulated cost {self.simulated:.6g} is {pct} {side} the solver's {self.claimed:.6g}"
        where = f" (row {self.row})" if self.row is not None else ""
        when = f" at t = {self.time:.4g} s" if self.time is not None else ""
        noun = {"limit": "limit", "defect": "range"}.get(self.kind, "scale")
        return f"{self.name}{where} by {pct} of its {noun} {self.scale:.3g}{when}"


def _fraction(amount, scale) -> np.ndarray:
    """amount / scale, with a zero scale read as 1 SI unit (see the module docstring)."""
    scale = np.asarray(scale, dtype=float)
    return np.asarray(amount, dtype=float) / np.where(scale > 0, scale, 1.0)


def limit_scales(lower, upper, values) -> np.ndarray:
    """Scale of each row of a constraint group (m,): the largest finite |bound|, else (bounds zero)
    the largest |value| of ``values`` (m, K) along the re-simulation, else 0."""
    bounds = np.abs(np.vstack(np.broadcast_arrays(np.asarray(lower, float), np.asarray(upper, float))))
    bounds = np.where(np.isfinite(bounds), bounds, 0.0).max(axis=0)
    values = np.abs(np.atleast_2d(values))
    own = values.max(axis=1) if values.size else np.zeros(bounds.shape)
    return np.where(bounds > 0, bounds, np.broadcast_to(own, bounds.shape))


def limit_miss(name: str, excess, scales, times=None) -> Miss:
    """The worst row and time of a group's ``excess`` (m, K) outside its bounds (SI), against
    ``scales`` (m,); ``times`` (K,) or None for an untimed group."""
    excess = np.atleast_2d(np.asarray(excess, dtype=float))
    if not excess.size:
        return Miss(name, "limit", 0.0, 0.0, float(np.max(scales, initial=0.0)))
    relative = _fraction(excess, np.asarray(scales, dtype=float)[:, None])
    row, column = np.unravel_index(int(np.argmax(relative)), relative.shape)
    return Miss(
        name,
        "limit",
        float(relative[row, column]),
        float(excess[row, column]),
        float(np.asarray(scales)[row]),
        None if times is None else float(times[column]),
        int(row) if excess.shape[0] > 1 else None,
    )


def state_scales(model, q, qd, x=None) -> np.ndarray:
    """Scale of each state (2n,): coordinates, then velocities, of the re-simulated ``q``, ``qd``
    (n, K), each the largest range (max - min) among the states of its unit (see the module
    docstring); with the first-order states ``x`` (nx, K), their ranges follow (2n + nx,)."""
    units = tuple(getattr(model, "coordinate_units", ()) or ())
    n = np.shape(q)[0]
    groups = units if len(units) == n else tuple(range(n))
    scales = []
    for block in (np.asarray(q, dtype=float), np.asarray(qd, dtype=float)):
        ranges = block.max(axis=1) - block.min(axis=1)
        scales.append(np.array([max(ranges[j] for j in range(n) if groups[j] == groups[i]) for i in range(n)]))
    if x is not None:
        x = np.asarray(x, dtype=float)
        scales.append(x.max(axis=1) - x.min(axis=1))
    return np.concatenate(scales)


def boundary_scales(bc, start, end, params, scales) -> np.ndarray:
    """Scale of each row of the boundary condition ``bc`` (m,) at the re-simulated ``start`` and
    ``end`` states (each (q, qd) or (q, qd, x) of flat vectors; an x entry None when the model has no
    first-order states): sum_i |de / dx_i| ``scales``_i over the state entries of its arguments
    (``scales`` as :func:`state_scales`), by central differences."""
    start = [np.ravel(v) for v in start if v is not None]
    end = [np.ravel(v) for v in end if v is not None]
    sizes = [v.size for v in start]
    x = np.concatenate(start + end).astype(float)
    weights = np.tile(np.asarray(scales, dtype=float), 2)
    cuts = np.cumsum(sizes * 2)[:-1]

    def value(y):
        parts = np.split(y, cuts)
        half = len(parts) // 2
        first, last = list(parts[:half]) + [None], list(parts[half:]) + [None]
        return np.real(np.ravel(np.asarray(bc.evaluate(first, last, params), dtype=complex)))

    total = np.zeros(np.size(value(x)))
    for i in np.flatnonzero(weights > 0):
        step = 1e-6 * max(1.0, abs(x[i]))
        plus, minus = x.copy(), x.copy()
        plus[i] += step
        minus[i] -= step
        total += np.abs(value(plus) - value(minus)) / (2 * step) * weights[i]
    return total


def boundary_miss(name: str, excess, scales) -> Miss:
    """The worst row of a boundary condition's ``excess`` (m,) outside its bounds, against ``scales``."""
    excess = np.ravel(np.asarray(excess, dtype=float))
    relative = _fraction(excess, scales)
    row = int(np.argmax(relative))
    return Miss(
        name,
        "boundary",
        float(relative[row]),
        float(excess[row]),
        float(np.ravel(scales)[row]),
        row=row if excess.size > 1 else None,
    )


def defect_miss(end_times, simulated, grid, scales, labels) -> Miss:
    """The worst ``state_defect``: ``simulated`` and ``grid`` states (2n, E) at the E window ends
    ``end_times`` (s), against ``scales`` (2n,) (:func:`state_scales`), each state named by
    ``labels`` (2n,)."""
    excess = np.abs(np.asarray(simulated, dtype=float) - np.asarray(grid, dtype=float))
    relative = _fraction(excess, np.asarray(scales, dtype=float)[:, None])
    row, column = np.unravel_index(int(np.argmax(relative)), relative.shape)
    return Miss(
        "state_defect",
        "defect",
        float(relative[row, column]),
        float(excess[row, column]),
        float(scales[row]),
        float(end_times[column]),
        str(labels[row]),
    )


def cost_miss(simulated: float, claimed: float) -> Miss:
    """The re-simulated cost against the solver's, relative to the solver's |cost|."""
    amount = float(simulated) - float(claimed)
    scale = abs(float(claimed))
    fraction = float(_fraction(abs(amount), scale))
    return Miss("cost", "cost", fraction, amount, scale, simulated=simulated, claimed=claimed)


def judge(misses: Sequence[Miss], tolerance: float = VERIFICATION_TOLERANCE) -> tuple[bool | None, str]:
    """``(verified, reason)`` from the misses of one re-simulation: False when some miss exceeds
    ``tolerance`` (a fraction of its scale), True when none does, None when there is nothing to
    judge. The reason names the quantities beyond the tolerance (groups first, the cost last), or
    the worst one within it."""
    misses = list(misses)
    if not misses:
        return None, "nothing to judge: no limits, boundary conditions or cost"
    groups = sorted((m for m in misses if m.kind != "cost"), key=lambda m: -m.fraction)
    costs = [m for m in misses if m.kind == "cost"]
    ordered = groups + costs
    tail = f" (tolerance {100 * tolerance:g} %)"
    beyond = [m for m in ordered if not m.fraction <= tolerance]
    if beyond:
        phrases = [m.describe() if m.kind == "cost" else f"the re-simulation violates {m.describe()}" for m in beyond]
        more = f"; {len(phrases) - 3} more beyond the tolerance" if len(phrases) > 3 else ""
        return False, "; ".join(phrases[:3]) + more + tail
    parts = []
    if groups and groups[0].fraction > 0:
        parts.append(f"the re-simulation violates at worst {groups[0].describe()}")
    elif groups:
        parts.append("the re-simulation violates no limit or boundary condition")
    if costs:
        parts.append(f"its cost is within {100 * costs[0].fraction:.3g} % of the solver's")
    return True, "; ".join(parts) + tail


def judge_limits(
    violations: Mapping, limits: Mapping, tolerance: float = VERIFICATION_TOLERANCE
) -> tuple[bool | None, str]:
    """The same rule on given worst violations (group -> SI) and limits (group -> SI): the verdict of
    a re-simulation reported as numbers only (groups without a finite non-zero limit left out)."""
    misses = [
        Miss(group, "limit", float(violations.get(group) or 0.0) / limit, float(violations.get(group) or 0.0), limit)
        for group, limit in limits.items()
        if limit and np.isfinite(limit) and group in violations
    ]
    if not misses:
        return None, "the re-simulation reports none of the limited groups"
    return judge(misses, tolerance)
