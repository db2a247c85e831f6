"""The control grid of the nested formulation: forces u(t) piecewise linear in time.

With control times s_0 = 0 < s_1 < ... < s_{M-1} = T and values c_j (nu each), the force at time t is

    u(t) = sum_j c_j phi_j(t),    phi_j the hat function of s_j (1 at s_j, 0 at the other s_i)

so the forces at the transcription's grid points t_k are U = C W^T with C (nu, M) and the
interpolation matrix W_kj = phi_j(t_k) (K, M). On the transcription grid itself (the default,
M = K) W is the identity: the values c_j are the nodal forces, as in the simultaneous formulations
(Newmark's u at its nodes), so both formulations pose the same discrete problem. A coarser control
grid (``control_points`` = M < K, uniform in time) has fewer variables.
"""

from __future__ import annotations

import numpy as np


def check_control_points(control_points) -> int | None:
    """``control_points`` as an int >= 2, or None (the transcription grid)."""
    if control_points is None:
        return None
    if isinstance(control_points, bool) or not isinstance(control_points, (int, np.integer)):
        raise TypeError(
            "control_points must be None (the forces at every grid point) or an integer >= 2 (a "
            f"uniform control grid, piecewise linear forces); got {type(control_points).__name__} {control_points!r}"
        )
    if control_points < 2:
        raise ValueError(
            "control_points must be None (the forces at every grid point) or an integer >= 2 (a "
            f"piecewise linear force needs two points at least); got {control_points}"
        )
    return int(control_points)


def control_times(grid: np.ndarray, control_points: int | None) -> np.ndarray:
    """The control times, s: the transcription grid ``grid`` itself (``control_points`` None), or
    ``control_points`` uniform times from grid[0] to grid[-1]."""
    grid = np.asarray(grid, dtype=float)
    if control_points is None:
        return grid.copy()
    return np.linspace(grid[0], grid[-1], control_points)


def interpolation_matrix(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """W (K, M): W_kj = phi_j(t_k), the hat functions of the control ``times`` at the points ``t``."""
    t, times = np.asarray(t, dtype=float), np.asarray(times, dtype=float)
    return np.column_stack([np.interp(t, times, np.eye(times.size)[j]) for j in range(times.size)])
