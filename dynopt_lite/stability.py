"""Step-size limits of the formulations, measured on the undamped oscillator q'' = -omega^2 q.

One step of a simultaneous formulation in simulation mode maps the nodal state (q_k, qd_k) linearly to
(q_{k+1}, qd_{k+1}) = A(omega h) (q_k, qd_k). The response stays bounded when the amplification
rho(A), the largest modulus of the eigenvalues of A, is at most one. :func:`amplification` obtains A
without any new discretization code: it simulates two steps (three grid points, h = 1 s, k = omega^2)
from the unit initial states with :func:`dynopt_lite.api.simulate_formulation`, whose two final states
are the columns of A^2, and returns sqrt(rho(A^2)). (For CD, a two-step scheme, the map from
(q_k, qd_k) is conjugate to its companion matrix through the equation of motion at node k, so the
eigenvalues are the same.) :func:`step_limit` finds, by bisection, the first omega h beyond which
rho > 1: the step must satisfy h < limit / omega_max, omega_max the model's highest natural frequency.

The conventional formulation integrates with Newmark's method (average acceleration by default), so
its limit is Newmark's.
"""
from __future__ import annotations

import math

import numpy as np

#: Amplification above 1 + this is unstable (round-off of the two-step simulation stays far below it).
UNSTABLE_ABOVE = 1e-9


def amplification(formulation: str, omega_h: float, **options) -> float:
    """Spectral radius of the one-step map of ``formulation`` for q'' = -omega^2 q at omega h.

    Parameters
    ----------
    formulation : str
        A simultaneous formulation ("tr", "hs", "cd", "newmark", "hermite", "spline").
    omega_h : float
        omega times the step h (dimensionless), > 0.
    **options
        Formulation options (e.g. ``beta``, ``gamma`` for Newmark).
    """
    from . import api
    from .models import Oscillator
    from .problem import Problem

    if not np.isfinite(omega_h) or omega_h <= 0:
        raise ValueError(f"omega_h must be a finite number > 0; got {omega_h!r}")
    columns = []
    for state in ((1.0, 0.0), (0.0, 1.0)):
        free = Problem(Oscillator(damping=0.0, force_amplitude=0.0, stiffness=float(omega_h) ** 2), 2.0,
                       initial_state=([state[0]], [state[1]]))
        result = api.simulate_formulation(free, formulation, 3, **options)
        if not result.success:
            raise RuntimeError(f"amplification: the {formulation} simulation failed: {result.message}")
        columns.append([result.q[0, -1], result.qd[0, -1]])
    return float(np.sqrt(np.max(np.abs(np.linalg.eigvals(np.array(columns).T)))))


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
    if formulation == "conventional":
        formulation = "newmark"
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
