"""Figures (presentation only): responses of designs, labelled Jacobian sparsity patterns, error estimates.

Every function draws numbers that the library computes (:func:`dynopt_lite.results.check_design`
for responses, :func:`dynopt_lite.compare.jacobian_structure` or an NLP's pattern for sparsity) and
returns the matplotlib Figure. Pass ``ax`` (or ``axes``) to draw into your own figure. Where there is no
display (CI, the command line) call ``matplotlib.use("Agg")`` before the first plot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def plot_responses(
    problem,
    designs: Mapping[str, Sequence[float]] | Sequence,
    labels: Sequence[str] | None = None,
    axes=None,
    samples: int = 2001,
):
    """Re-simulated responses of several designs: the min-max response and every path constraint
    relative to its limit.

    Parameters
    ----------
    problem : Problem
        With a peak cost and/or path constraints (e.g. the suspension).
    designs : mapping label -> design vector (SI, in ``problem.design_names`` order), or a sequence of
        design vectors with ``labels``
    axes : pair of Axes, optional
        (top: the min-max response, e.g. the seat acceleration in m/s^2; bottom: each path constraint
        divided by its limit, so that +-1 are the limits).
    samples : int
        Time points of the plot.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .problem import Response
    from .results import check_design

    if not isinstance(designs, Mapping):
        designs = list(designs)
        labels = list(labels) if labels is not None else [f"design {i + 1}" for i in range(len(designs))]
        if len(labels) != len(designs):
            raise ValueError(f"plot_responses: {len(designs)} designs but {len(labels)} labels")
        designs = dict(zip(labels, designs))
    if not designs:
        raise ValueError("plot_responses: give at least one design")
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    fig = axes[0].figure
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ("-", "--", ":", "-.")
    cost = problem.cost
    for index, (label, design) in enumerate(designs.items()):
        design = np.asarray(design, dtype=float)
        check = check_design(problem, design, samples=samples)
        t = check.times
        q, qd, qdd, u = check.trajectory(t)
        response = Response(t, q, qd, qdd, u, problem.parameters(design))
        style = styles[index % len(styles)]
        if cost is not None and cost.peak is not None:
            r = np.real(np.ravel(cost.peak(response)))
            axes[0].plot(t, r, style, color="k" if index == 0 else colours[0], label=f"{label}: peak {check.peak:.3g}")
        for j, pc in enumerate(problem.path_constraints):
            values = np.atleast_2d(np.real(pc.fn(response)))
            limit = np.max(
                np.abs(
                    np.concatenate(
                        [
                            np.ravel(np.broadcast_to(pc.lower, (pc.size,))),
                            np.ravel(np.broadcast_to(pc.upper, (pc.size,))),
                        ]
                    )
                )
            )
            limit = limit if np.isfinite(limit) and limit > 0 else 1.0
            for row in values:
                axes[1].plot(
                    t,
                    row / limit,
                    style,
                    color=colours[j % len(colours)],
                    lw=1.2,
                    label=pc.name if index == 0 else None,
                )
        axes[1].plot([], [], style, color="0.3", label=label)  # line style = design
    response_name = "min-max response"
    if cost is not None and cost.peak is not None:
        response_name = getattr(cost.peak, "__name__", cost.peak_name).replace("_", " ")
    unit = " (m/s$^2$)" if getattr(problem, "name", "") == "suspension" else ""
    axes[0].set_ylabel(response_name + unit)
    axes[0].axhline(0.0, color="0.7", lw=0.8)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(
        f"{getattr(problem, 'name', 'problem')}: responses re-simulated with a tight-tolerance integrator"
    )
    for level in (-1.0, 1.0):
        axes[1].axhline(level, color="r", lw=1.0, ls="--")
    axes[1].set_ylabel("path constraint / its limit")
    axes[1].set_xlabel("t (s)")
    axes[1].legend(loc="upper right", fontsize=7, ncol=2)
    return fig


def plot_sparsity(pattern, blocks=None, ax=None, title: str | None = None, markersize: float | None = None):
    """Spy plot of a constraint Jacobian with labelled row groups and column blocks.

    Parameters
    ----------
    pattern : sparse matrix or array
        The nonzero pattern (e.g. ``NLP.constraint_jacobian_pattern()``).
    blocks : (row_groups, column_blocks), optional
        Lists of (name, start, stop), e.g. ``transcription.jacobian_blocks()``; drawn as boundary
        lines with the names at the block centres.
    ax : Axes, optional
    title : str, optional
    markersize : float, optional
        Default: chosen from the matrix size.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import scipy.sparse as sp

    plt = _pyplot()
    matrix = sp.coo_matrix(pattern)
    n_rows, n_cols = matrix.shape
    if ax is None:
        width = 8.0
        height = float(np.clip(width * n_rows / max(n_cols, 1), 4.0, 11.0))
        fig, ax = plt.subplots(figsize=(width, height), constrained_layout=True)
    fig = ax.figure
    if markersize is None:  # about one cell of the matrix, in points
        box = ax.get_position()
        cell = min(box.width * fig.get_figwidth() / max(n_cols, 1), box.height * fig.get_figheight() / max(n_rows, 1))
        markersize = float(np.clip(72.0 * cell, 0.5, 5.0))
    ax.plot(matrix.col, matrix.row, "s", ms=markersize, color="C0", mec="none")
    ax.set_xlim(-0.5, n_cols - 0.5)
    ax.set_ylim(n_rows - 0.5, -0.5)
    if blocks is not None:
        row_groups, column_blocks = blocks
        for _, start, _ in row_groups[1:]:
            ax.axhline(start - 0.5, color="0.5", lw=0.6)
        for _, start, _ in column_blocks[1:]:
            ax.axvline(start - 0.5, color="0.5", lw=0.6)
        positions, labels = _block_labels(row_groups, n_rows)
        ax.set_yticks(positions)
        ax.set_yticklabels(labels, fontsize=7)
        ax.xaxis.tick_top()
        positions, labels = _block_labels(column_blocks, n_cols)
        ax.set_xticks(positions)
        ax.set_xticklabels(labels, fontsize=7, rotation=30, ha="left")
    ax.set_xlabel(f"variables ({n_cols})")
    ax.set_ylabel(f"constraints ({n_rows})")
    if title:
        ax.set_title(title, fontsize=9, pad=24 if blocks is not None else 6)
    return fig


def _block_labels(blocks, total: int, smallest: float = 0.03):
    """Tick positions and labels "name (size)" at block centres; runs of blocks smaller than
    ``smallest`` of the total share one label, so that names do not overprint."""
    positions, labels, run = [], [], []

    def flush():
        if run:
            start, stop = run[0][1], run[-1][2]
            positions.append((start + stop - 1) / 2)
            labels.append(", ".join(name for name, _, _ in run) + f" ({stop - start})")
            run.clear()

    for name, start, stop in blocks:
        if stop - start < smallest * total:
            run.append((name, start, stop))
            continue
        flush()
        positions.append((start + stop - 1) / 2)
        labels.append(f"{name} ({stop - start})")
    flush()
    return positions, labels


# -- the suspension over its bump --------------------------------------------------------------------
def _spring(x, y_bottom, y_top, width: float = 0.06, coils: int = 5):
    """Zig-zag polyline of a spring on the vertical x = const from y_bottom to y_top."""
    s = np.linspace(0.0, 1.0, 2 * coils + 3)
    offsets = np.zeros_like(s)
    offsets[2:-2:2], offsets[3:-2:2] = width, -width
    return x + offsets, y_bottom + s * (y_top - y_bottom)


def _damper(x, y_bottom, y_top, width: float = 0.05):
    """Polylines of a dashpot (cylinder fixed below, piston rod from above) from y_bottom to y_top."""
    middle = (y_bottom + y_top) / 2
    cylinder = (
        [x - width, x - width, x + width, x + width],
        [middle + 0.06, middle - 0.06, middle - 0.06, middle + 0.06],
    )
    rods = (
        [x, x, np.nan, x, x, np.nan, x - 0.7 * width, x + 0.7 * width],
        [y_bottom, middle - 0.06, np.nan, middle, y_top, np.nan, middle, middle],
    )
    return cylinder, rods


def animate_suspension(
    problem,
    designs: Mapping[str, Sequence[float]],
    frames: int = 40,
    exaggeration: float = 5.0,
    interval_ms: int = 80,
    dpi: int = 72,
):
    """Animation of the 5-DOF suspension over its bump: several designs side by side, and a cursor
    that moves along their seat accelerations.

    Each design is re-simulated with the library's tight-tolerance integrator
    (:func:`dynopt_lite.simulation.simulate`). The picture moves with the vehicle: the road passes
    under the wheels. Every vertical displacement (road, wheels, body heave and pitch, seat) is
    multiplied by ``exaggeration``, stated in the title; the rest positions and the lengths along the
    vehicle are to scale. Tyres, suspensions and seat are drawn as a spring beside a damper.

    Parameters
    ----------
    problem : Problem
        A suspension problem (:func:`dynopt_lite.examples.suspension.suspension_problem`).
    designs : mapping label -> design vector or verification
        The designs to show (e.g. the start and the optimum): a design vector in the problem's order
        (simulated here), or a :class:`dynopt_lite.results.Verification` of one (``check_design``,
        ``Solution.verify()``), whose re-simulated trajectory is used as it is.
    frames : int
        Number of frames over [0, T] (keep it small in fast mode: each costs a redraw).
    exaggeration : float
        Factor on every vertical displacement, > 0.
    interval_ms : int
        Delay between frames, ms.
    dpi : int
        Resolution of the frames (``to_jshtml`` renders every frame at this resolution).

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Show it in a notebook with ``IPython.display.HTML(animation.to_jshtml())``.
    """
    from matplotlib.animation import FuncAnimation

    from .simulation import simulate

    if not designs:
        raise ValueError("designs must name at least one design (label -> design vector)")
    if not np.isfinite(exaggeration) or exaggeration <= 0:
        raise ValueError(f"exaggeration must be a finite number > 0; got {exaggeration!r}")
    if not isinstance(frames, int) or frames < 2:
        raise ValueError(f"frames must be an integer >= 2; got {frames!r}")
    plt = _pyplot()
    model = problem.model
    p0 = model.parameter_map(problem.parameters(problem.design_start()))
    a, b, d, v = (float(p0[name]) for name in ("a", "b", "d", "v"))
    t_plot = np.linspace(0.0, problem.horizon, 400)
    t_frames = np.linspace(0.0, problem.horizon, frames)
    runs = {}
    for label, design in designs.items():
        trajectory = getattr(design, "trajectory", None)
        if trajectory is None:
            trajectory = simulate(problem, design)
        qdd_plot = trajectory(t_plot)[2]
        q_frames = trajectory(t_frames)[0]
        runs[label] = {"acceleration": qdd_plot[0], "q": q_frames}
    E = float(exaggeration)
    wheel, body, seat = 0.3, 0.9, 1.4  # rest heights of the drawing, m
    x_front, x_rear, x_seat = 0.0, -(a + b), -a + d  # along the vehicle, front wheel at 0
    s_road = np.linspace(x_rear - 1.5, x_front + 1.5, 300)

    fig = plt.figure(figsize=(4.2 * len(runs), 5.0), dpi=dpi)
    grid_spec = fig.add_gridspec(2, len(runs), height_ratios=[1.4, 1.0], hspace=0.15)
    scenes = [fig.add_subplot(grid_spec[0, j]) for j in range(len(runs))]
    ax_acc = fig.add_subplot(grid_spec[1, :])
    for j, (label, run) in enumerate(runs.items()):
        ax_acc.plot(t_plot, run["acceleration"], color=f"C{j}", label=label)
    cursor = ax_acc.axvline(0.0, color="k", lw=1)
    dots = [ax_acc.plot([], [], "o", color=f"C{j}")[0] for j in range(len(runs))]
    ax_acc.set_xlabel("t (s)")
    ax_acc.set_ylabel("seat acceleration (m/s²)")
    ax_acc.legend(loc="upper right", fontsize="small")
    fig.suptitle(f"vertical displacements exaggerated {E:g} times (lengths along the vehicle to scale)")

    def strut(ax, x, y_low, y_high, colour):
        xs, ys = _spring(x - 0.08, y_low, y_high)
        ax.plot(xs, ys, color=colour, lw=1)
        (cx, cy), (rx, ry) = _damper(x + 0.08, y_low, y_high)
        ax.plot(cx, cy, color=colour, lw=1)
        ax.plot(rx, ry, color=colour, lw=1)

    def draw(k):
        t = t_frames[k]
        for j, (ax, (label, run)) in enumerate(zip(scenes, runs.items())):
            ax.clear()
            z1, z2, theta, z4, z5 = run["q"][:, k]
            ax.fill_between(s_road, -0.2, E * model.road_profile(v * t + s_road, p0), color="0.85")
            y_front, y_rear = (E * model.road_profile(v * t + x, p0) for x in (x_front, x_rear))
            front_wheel, rear_wheel = wheel + E * z4, wheel + E * z5
            front_body, rear_body = body + E * (z2 + a * theta), body + E * (z2 - b * theta)
            seat_base, seat_mass = body + E * (z2 + d * theta), seat + E * z1
            strut(ax, x_front, y_front, front_wheel, "0.3")
            strut(ax, x_rear, y_rear, rear_wheel, "0.3")
            strut(ax, x_front, front_wheel, front_body, f"C{j}")
            strut(ax, x_rear, rear_wheel, rear_body, f"C{j}")
            strut(ax, x_seat, seat_base, seat_mass, "C3")
            ax.plot(
                [x_rear - 0.3, x_front + 0.3],
                [
                    rear_body - 0.3 * (front_body - rear_body) / (a + b),
                    front_body + 0.3 * (front_body - rear_body) / (a + b),
                ],
                lw=5,
                color=f"C{j}",
                solid_capstyle="round",
            )
            ax.plot([x_front, x_rear], [front_wheel, rear_wheel], "o", ms=16, color="0.2")
            ax.plot([x_seat], [seat_mass], "s", ms=12, color="C3")
            ax.set_xlim(s_road[0], s_road[-1])
            ax.set_ylim(-0.2, seat + 0.6)
            ax.set_aspect("equal")
            ax.set_title(f"{label}, t = {t:.2f} s", fontsize="small")
            ax.set_xticks([])
            ax.set_yticks([])
        cursor.set_xdata([t, t])
        for dot, run in zip(dots, runs.values()):
            dot.set_data([t], [np.interp(t, t_plot, run["acceleration"])])
        return [cursor, *dots]

    draw(0)
    animation = FuncAnimation(fig, draw, frames=frames, interval=interval_ms)
    plt.close(fig)
    return animation


#: the panels of :func:`plot_history`: (history key, axis label), drawn on a log scale except the first
HISTORY_PANELS = (
    ("objective", "objective (cost units)"),
    ("primal_infeasibility", "primal infeasibility"),
    ("dual_infeasibility", "dual infeasibility"),
    ("barrier_parameter", "barrier parameter"),
)


def plot_history(solutions, labels: Sequence[str] | None = None, axes=None):
    """Iteration histories (:attr:`~dynopt_lite.results.Solution.history`) side by side: objective,
    primal and dual infeasibility and barrier parameter against the iteration.

    Parameters
    ----------
    solutions : Solution or sequence of Solutions
        A key a solver does not report (SLSQP's dual infeasibility, an SQP's barrier parameter) is left
        out of that panel.
    labels : sequence of str, optional
        Default: "formulation/backend/solver".
    axes : four Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .results import Solution

    solutions = [solutions] if isinstance(solutions, Solution) else list(solutions)
    if not solutions or not all(isinstance(s, Solution) for s in solutions):
        raise TypeError("plot_history: give a Solution or a non-empty sequence of Solutions")
    if labels is None:
        labels = [f"{s.formulation}/{s.backend}/{s.solver}" for s in solutions]
    labels = list(labels)
    if len(labels) != len(solutions):
        raise ValueError(f"plot_history: {len(solutions)} solutions but {len(labels)} labels")
    empty = [label for label, s in zip(labels, solutions) if not s.history]
    if empty:
        raise ValueError(f"plot_history: no iteration history in {', '.join(empty)}")
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    axes = np.ravel(axes)
    if axes.size != len(HISTORY_PANELS):
        raise ValueError(f"plot_history: axes must hold {len(HISTORY_PANELS)} Axes; got {axes.size}")
    for solution, label in zip(solutions, labels):
        for ax, (key, _) in zip(axes, HISTORY_PANELS):
            points = [(e["iteration"], e[key]) for e in solution.history if e.get(key) is not None]
            if key != "objective":
                points = [(k, v) for k, v in points if v > 0]
            if points:
                ax.plot(*zip(*points), marker=".", label=label)
    for index, (ax, (_key, title)) in enumerate(zip(axes, HISTORY_PANELS)):
        if index:
            ax.set_yscale("log")
        ax.set_ylabel(title)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("iteration")
    axes[0].legend()
    return axes[0].figure


def plot_error_estimate(solution, ax=None, estimate=None):
    """The error estimate of a Solution per grid interval, as steps over time
    (:meth:`~dynopt_lite.results.Solution.error_estimate`).

    Draws the relative local error of each interval (largest over the state rows), the relative mean
    residual of each equation of motion, and a tick per grid point along the bottom so that the
    grid's density is visible under the estimate.

    Parameters
    ----------
    solution : Solution
    ax : Axes, optional
    estimate : ErrorEstimate, optional
        Default: ``solution.error_estimate()``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .error_estimate import ErrorEstimate

    estimate = solution.error_estimate() if estimate is None else estimate
    if not isinstance(estimate, ErrorEstimate):
        raise TypeError(f"plot_error_estimate: estimate must be an ErrorEstimate; got {type(estimate).__name__}")
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.5), constrained_layout=True)
    edges = np.append(estimate.intervals[:, 0], estimate.intervals[-1, 1])
    tiny = np.finfo(float).tiny

    def steps(values, **style):
        ax.stairs(np.maximum(values, tiny), edges, baseline=None, **style)

    steps(estimate.per_interval, color="C0", lw=1.6, label="relative local error (largest state row)")
    for i, name in enumerate(solution.problem.model.coordinate_names):
        steps(estimate.relative_residual[i], color=f"C{i + 1}", lw=0.9, ls="--", label=f"relative residual: {name}")
    ax.set_yscale("log")
    ax.plot(edges, np.zeros_like(edges), "|", color="0.4", ms=8, transform=ax.get_xaxis_transform(), clip_on=False)
    ax.set_xlabel(f"t (s); ticks: the {edges.size} grid points")
    ax.set_ylabel("per interval")
    ax.set_title(f"{solution.formulation}: estimated largest relative state error {estimate.max():.2g}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=7)
    return ax.figure
