"""Step-size stability of the simultaneous formulations, measured on the formulations themselves.

For the undamped free vibration qdd = -omega^2 q every simultaneous formulation, run as a simulation
(:func:`dynopt_lite.simulate_formulation`), maps the nodal state linearly from one grid point to the
next, (q_{k+1}, qd_{k+1}) = A(omega h) (q_k, qd_k). The response stays bounded when the
**amplification** rho(A), the largest modulus of the eigenvalues of A, is at most one; it then depends
on the product omega h only.

    two_step_map()    the matrix A(omega h)^2 of a formulation, column by column from two simulations
    amplification()   the spectral radius rho(A), the square root of that of A^2
    is_stable()       rho(A) <= 1 (to round-off)
    step_limit()      the first omega h beyond which rho(A) > 1, by bisection: a model whose highest
                      natural frequency is omega_max needs h < step_limit / omega_max

For CD, a two-step scheme, the map from (q_k, qd_k) is conjugate to its companion matrix through the
equation of motion at node k, so the eigenvalues are the same. The conventional formulation integrates
with Newmark's method (average acceleration by default), so its limit is Newmark's.

Nothing here writes a formulation's relations: the map is read off the formulation's own solution of
the square system, so that a change of a formulation changes its measured stability too.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .api import simulate_formulation
from .formulations import step_map_formulation
from .models.oscillator import Oscillator
from .problem import Problem
from .validation import check_finite_scalar

__all__ = ["amplification", "is_stable", "step_limit", "two_step_map"]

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
        free = Problem(
            Oscillator(damping=0.0, force_amplitude=0.0, stiffness=omega_h**2),
            float(_NODES - 1),
            initial_state=([state[0]], [state[1]]),
            name="free_vibration",
        )
        with warnings.catch_warnings():  # two steps of any omega h is the measurement, not a coarse grid
            warnings.filterwarnings("ignore", message=r"nodes = \d+ is too coarse", category=UserWarning)
            result = simulate_formulation(free, formulation, _NODES, **formulation_options)
        if not result.success:
            raise ValueError(
                f"two_step_map: the {formulation} simulation at omega h = {omega_h} failed: {result.message}"
            )
        columns.append([result.q[0, -1], result.qd[0, -1]])
    return np.array(columns).T


def amplification(formulation: str, omega_h: float, **formulation_options) -> float:
    """Spectral radius rho(A(omega h)) of a formulation's one-step map on the undamped oscillator:
    at most one where a step of ``omega_h`` is stable. The eigenvalues of A^2 (:func:`two_step_map`)
    are the squares of those of A, so rho(A) = sqrt(rho(A^2))."""
    two_steps = two_step_map(formulation, omega_h, **formulation_options)
    return float(np.sqrt(np.max(np.abs(np.linalg.eigvals(two_steps)))))


#: Amplification above 1 + this is unstable (round-off of the two-step simulation stays far below it).
UNSTABLE_ABOVE = 1e-9


def is_stable(formulation: str, omega_h: float, **options) -> bool:
    """``amplification(...) <= 1 + UNSTABLE_ABOVE``."""
    return amplification(formulation, omega_h, **options) <= 1 + UNSTABLE_ABOVE


#: Default omega h samples of :func:`step_limit`: every 0.1 up to 8 (fine enough for Hermite's unstable
#: window between 3 and 2 sqrt(3)), then a few large steps up to 100.
SAMPLES = tuple(np.round(np.arange(0.1, 8.0, 0.1), 10)) + tuple(np.geomspace(8.0, 100.0, 6))


def step_limit(formulation: str, samples=SAMPLES, tolerance: float = 1e-6, **options) -> float:
    """The largest omega h below which ``formulation`` is stable from omega h -> 0 on; ``inf`` when every
    sample is stable.

    ``samples`` (increasing omega h values) are tested in turn; the first unstable one and the stable
    one before it are refined by bisection to ``tolerance``. Windows of stability beyond the first
    limit (Hermite's, for one) do not count: every mode of a model must be stable at once. The
    conventional formulation has the limit of its Newmark integrator.
    """
    formulation = step_map_formulation(formulation)  # the nested formulation: its integrator's
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 1 or samples.size == 0 or np.any(samples <= 0) or np.any(np.diff(samples) <= 0):
        raise ValueError("samples must be a non-empty increasing sequence of omega h values > 0")
    previous = 0.0
    for value in samples:
        if not is_stable(formulation, value, **options):
            lower, upper = previous, float(value)
            while upper - lower > tolerance:
                middle = (lower + upper) / 2
                if is_stable(formulation, middle, **options):
                    lower = middle
                else:
                    upper = middle
            return (lower + upper) / 2
        previous = float(value)
    return math.inf
