"""Step-size stability of the simultaneous formulations, measured on the formulations themselves.

For the undamped free vibration qdd = -omega^2 q every simultaneous formulation, run as a simulation
(:func:`dynopt_lite.simulate_formulation`), maps the nodal state linearly from one grid point to the
next, (q_{k+1}, qd_{k+1}) = A(omega h) (q_k, qd_k). The response stays bounded when the
**amplification** rho(A), the largest modulus of the eigenvalues of A, is at most one; it then depends
on the product omega h only.

    two_step_map()    the matrix A(omega h)^2 of a formulation, column by column from two simulations
    amplification()   the spectral radius rho(A), the square root of that of A^2

Nothing here writes a formulation's relations: the map is read off the formulation's own solution of
the square system, so that a change of a formulation changes its measured stability too.
"""
from __future__ import annotations

import numpy as np

from .api import simulate_formulation
from .models.oscillator import Oscillator
from .problem import Problem
from .validation import check_finite_scalar

__all__ = ["amplification", "two_step_map"]

#: grid points of the measuring simulation: two steps, so that the map is read away from the start
#: (a formulation's first step may use a starting stencil, e.g. CD's fictitious node)
_NODES = 3


def two_step_map(formulation: str, omega_h: float, **formulation_options) -> np.ndarray:
    """The two-step map A(omega h)^2 of a formulation on the undamped oscillator, (2, 2).

    Two simulations over two steps of h = 1 s with omega = ``omega_h`` rad/s, from the unit states
    (1, 0) and (0, 1), give its columns: the nodal (q, qd) at the third grid point.

    Parameters
    ----------
    formulation : str
        A simultaneous formulation ("tr", "hs", "cd", "newmark", "hermite", "spline").
    omega_h : float
        The natural frequency times the step, > 0 (dimensionless).
    **formulation_options
        Passed to :func:`dynopt_lite.simulate_formulation` (e.g. ``beta=1/6`` for Newmark).

    Raises
    ------
    ValueError
        For a non-positive ``omega_h`` or a simulation that does not converge.
    """
    omega_h = check_finite_scalar("omega_h (natural frequency times step)", omega_h, positive=True)
    columns = []
    for state in ((1.0, 0.0), (0.0, 1.0)):
        free = Problem(Oscillator(damping=0.0, force_amplitude=0.0, stiffness=omega_h**2), float(_NODES - 1),
                       initial_state=([state[0]], [state[1]]), name="free_vibration")
        result = simulate_formulation(free, formulation, _NODES, **formulation_options)
        if not result.success:
            raise ValueError(f"two_step_map: the {formulation} simulation at omega h = {omega_h} failed: "
                             f"{result.message}")
        columns.append([result.q[0, -1], result.qd[0, -1]])
    return np.array(columns).T


def amplification(formulation: str, omega_h: float, **formulation_options) -> float:
    """Spectral radius rho(A(omega h)) of a formulation's one-step map on the undamped oscillator:
    at most one where a step of ``omega_h`` is stable. The eigenvalues of A^2 (:func:`two_step_map`)
    are the squares of those of A, so rho(A) = sqrt(rho(A^2))."""
    two_steps = two_step_map(formulation, omega_h, **formulation_options)
    return float(np.sqrt(np.max(np.abs(np.linalg.eigvals(two_steps)))))
