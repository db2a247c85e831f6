"""What the SQP records of every iterate: the history row and the verbose line.

One row per iterate (:attr:`dynopt_lite.solvers.RawResult.history`): objective, primal and dual
infeasibility, complementarity, merit value and largest penalty; for the iterations that took a step
also the step length, regularization delta, QP status (``"working_set"`` for a step of the
working-set step alone) and solves, elastic mode, second-order correction, the number of active
inequality rows and of rows whose active status changed since the last QP (the active-set changes),
and the time of the iteration by part (``time_derivatives_s``, ``time_regularization_s``,
``time_working_set_s``, ``time_qp_s``, ``time_line_search_s``) and in all (``time_s``).
"""

from __future__ import annotations

import numpy as np

#: the parts of an iteration whose wall time is recorded
PARTS = ("derivatives", "regularization", "working_set", "qp", "line_search")


def new_timing() -> dict:
    """Zero seconds for every part of :data:`PARTS` (accumulated over a solve)."""
    return dict.fromkeys(PARTS, 0.0)


def iterate_row(iteration: int, objective, primal, dual, complementarity, merit, nu) -> dict:
    """The row of an iterate: what the convergence test reads, the merit value and the largest penalty."""
    return {
        "iteration": iteration,
        "objective": objective,
        "primal_infeasibility": primal,
        "dual_infeasibility": dual,
        "complementarity": complementarity,
        "merit": merit,
        "penalty": float(np.max(nu, initial=0.0)),
    }


def qp_fields(step, solves: int, now_active, last_active) -> dict:
    """The row's fields of steps 2 and 3: the regularization and QP of ``step``
    (:class:`dynopt_lite.solvers.sqp.loop.Step`) after ``solves`` QP solves, and the active inequality
    rows ``now_active`` against those of the last QP (``last_active``, None at the first)."""
    changes = now_active != last_active if last_active is not None else now_active
    return {
        "regularization": step.delta,
        "qp_status": step.qp_status,
        "qp_iterations": step.qp_iterations,
        "working_set_step": step.working_set_used,
        "elastic": step.elastic,
        "qp_solves": solves,
        "active_constraints": int(np.sum(now_active)),
        "active_set_changes": int(np.sum(changes)),
    }


def search_fields(search, merit, nu, seconds, timing: dict, before: dict) -> dict:
    """The row's fields of step 4 (``search``: :class:`dynopt_lite.solvers.sqp.merit.SearchResult`,
    ``merit``: phi at the iterate with the step's penalties ``nu``) and the iteration's time, in all
    (``seconds``) and by part (``timing`` now against ``before``, its value when the iteration began)."""
    return {
        "step_length": search.alpha if search.y is not None else 0.0,
        "second_order_correction": search.correction is not None,
        "merit": merit,
        "penalty": float(np.max(nu, initial=0.0)),
        "time_s": seconds,
        **{f"time_{part}_s": timing[part] - before[part] for part in timing},
    }


def verbose_line(row: dict, alpha: float) -> str:
    """One line of an iteration that took a step (``row``: its history row; ``alpha``: the last step
    length the line search tried)."""
    return (
        f"{row['iteration']:4d} f={row['objective']:.8e} pr={row['primal_infeasibility']:.2e} "
        f"du={row['dual_infeasibility']:.2e} delta={row['regularization']:.1e} "
        f"alpha={alpha:.2e}{' soc' if row['second_order_correction'] else ''} nu={row['penalty']:.2e} "
        f"active={row['active_constraints']} "
        f"changes={row['active_set_changes']} qp={row['qp_status']}{' elastic' if row['elastic'] else ''} "
        f"solves={row['qp_solves']} t={row['time_s']:.2f}"
    )
