"""Figures of parameter studies (presentation only; every number comes from a :class:`SweepResult`).

* :func:`plot_front`: a Pareto front, the optimal cost against a limit, with the multipliers' slope
  dJ*/d limit drawn as a tangent at every point (the multipliers as prices of the limit), and the
  points where the active set changes marked;
* :func:`plot_cost_of_transport`: the gait's effort per metre walked, J* / S, against the speed (and,
  for a grid over the step length too, the best step length at each speed);
* :func:`plot_multistart`: a histogram of the optima a multi-start found, admissible ones marked.

Each returns the matplotlib Figure; pass ``ax`` to draw into your own axes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_front", "plot_cost_of_transport", "plot_multistart"]


def _axes(ax, size=(6.4, 4.0)):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=size)
        return fig, ax
    return ax.figure, ax


def plot_front(result, parameter: str, ax=None, cost_label: str = "optimal cost J*", unit: str = "", **where):
    """The optimal cost along ``parameter`` (rows matching ``where``, e.g. ``formulation="hs"``), the
    tangent of slope dJ*/d parameter (from the multipliers) at each point, spanning half the distance
    to its neighbours, and a ring around points whose active set differs from a neighbour's."""
    fig, ax = _axes(ax)
    front = [e for e in result.front(parameter, **where) if e["success"] and e["cost"] is not None]
    values = np.array([e["value"] for e in front])
    costs = np.array([e["cost"] for e in front])
    ax.plot(values, costs, "o-", color="C0", label="optimum J*(limit)")
    spacing = np.min(np.diff(values)) if values.size > 1 else 1.0
    for i, entry in enumerate(front):
        if entry["slope"] is None:
            continue
        dx = np.array([-0.35, 0.35]) * spacing
        ax.plot(
            entry["value"] + dx,
            entry["cost"] + entry["slope"] * dx,
            "-",
            color="C3",
            lw=2,
            label="dJ*/d limit from the multipliers" if i == 0 else None,
        )
    changed = [
        i
        for i in range(len(front))
        if (i > 0 and front[i]["active_set"] != front[i - 1]["active_set"])
        or (i + 1 < len(front) and front[i]["active_set"] != front[i + 1]["active_set"])
    ]
    if changed:
        ax.plot(values[changed], costs[changed], "o", mfc="none", mec="k", ms=12, label="active set changes")
    ax.set_xlabel(f"{parameter}" + (f" ({unit})" if unit else ""))
    ax.set_ylabel(cost_label)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def plot_cost_of_transport(result, ax=None, speed: str = "speed", step_length: str = "step_length", **where):
    """J* / S (N^2 m s: the torque effort per metre walked) against the walking speed; with a grid
    over ``step_length`` as well, the least J* / S at each speed and, on a second axis, the step
    length that gives it (the step length is a parameter of the study, not a free variable of the
    problem). The step length of the default step is read from the gait example when not swept."""
    from ..examples.gait import STEP_LENGTH

    fig, ax = _axes(ax)
    best = {}
    for row in result.rows:
        if not row["success"] or row["cost"] is None or speed not in row["parameters"]:
            continue
        if not all(row.get(k, row["parameters"].get(k)) == v for k, v in where.items()):
            continue
        length = row["parameters"].get(step_length, STEP_LENGTH)
        value = row["cost"] / length
        v = row["parameters"][speed]
        if v not in best or value < best[v][0]:
            best[v] = (value, length)
    speeds = np.array(sorted(best))
    ax.plot(speeds, [best[v][0] for v in speeds], "o-", color="C0")
    ax.set_xlabel("walking speed V (m/s)")
    ax.set_ylabel("effort per metre J*/S (N$^2$ m s)")
    ax.grid(alpha=0.3)
    lengths = {best[v][1] for v in speeds}
    if len(lengths) > 1:
        twin = ax.twinx()
        twin.plot(speeds, [best[v][1] for v in speeds], "s--", color="C1")
        twin.set_ylabel("best step length S (m)", color="C1")
    else:
        ax.set_title(f"step length fixed at S = {lengths.pop() if lengths else STEP_LENGTH:g} m", fontsize="small")
    return fig


def plot_multistart(result, ax=None, bins: int = 20, **where):
    """A histogram of the optimal costs of a multi-start (successful rows matching ``where``),
    admissible optima (the example's verdict, e.g. the gait's admissibility, else ``verified``) in
    one colour, the others in another; the default start's optimum marked by a line."""
    from .sweep import admissible

    fig, ax = _axes(ax)
    rows = [
        r
        for r in result.rows
        if r["success"]
        and r["cost"] is not None
        and all(r.get(k, r["parameters"].get(k)) == v for k, v in where.items())
    ]
    costs = np.array([r["cost"] for r in rows])
    good = np.array([admissible(r) is True for r in rows], dtype=bool)
    edges = np.histogram_bin_edges(costs, bins=bins) if costs.size else bins
    ax.hist(
        [costs[good], costs[~good]],
        bins=edges,
        stacked=True,
        color=["C2", "C7"],
        label=["admissible", "not admissible"],
    )
    default = [r["cost"] for r in rows if r["start"].get("index", 0) == 0]
    if default:
        ax.axvline(default[0], color="k", ls="--", label="default start")
    ax.set_xlabel("optimal cost J*")
    ax.set_ylabel("starts")
    ax.legend(fontsize="small")
    return fig
