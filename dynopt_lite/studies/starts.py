"""Starts of a multi-start study: the default start and seeded or structured perturbations of it.

Start 0 is always the default: the example's initial guess (or :func:`dynopt_lite.solve`'s
"simulation" from the problem's starting design). Start k >= 1 perturbs it:

* the starting design, on a log scale for variables with positive bounds
  (``x_k = x_0 exp(spread xi)``), on the bound range otherwise (``x_k = x_0 + spread (upper - lower) xi / 2``),
  clipped to the bounds;
* the starting trajectory, when the example gives one (the gait, the arm): ``q_k(t) = q_0(t) +
  sum_m a_m sin(m pi t / T)`` for m = 1..:data:`MODES` (amplitudes ``a_m`` in the coordinates' units,
  rad for joint angles), so the positions at t = 0 and T are those of the default guess; qd and qdd
  are differentiated exactly and the forces kept.

``kind="random"``: xi and a_m / spread are standard normal, from ``numpy.random.default_rng([seed, k])``
(the same start on every machine and worker). ``kind="structured"``: start k takes xi = +-1 by the
binary digits of k (the corners of a box around the default design) and a single mode
m = 1 + (k - 1) mod MODES of amplitude +-spread on every coordinate, the sign alternating with k.
"""

from __future__ import annotations

import numpy as np

from ..validation import check_choice, check_finite_scalar, check_int

#: Number of sine modes in a trajectory perturbation.
MODES = 3
#: Kinds of perturbed start.
KINDS = ("random", "structured")

__all__ = ["MODES", "KINDS", "start_specs", "perturbed_start"]


def start_specs(count: int = 1, kind: str = "random", seed: int = 0, spread: float = 0.2) -> list[dict]:
    """The starts of a study: ``[{"kind": "default", "index": 0}, {"kind": kind, "index": k, "seed":
    seed, "spread": spread}, ...]``, ``count`` in all."""
    count = check_int("starts", count, 1)
    check_choice("start kind", kind, KINDS)
    seed = check_int("seed", seed, 0)
    spread = check_finite_scalar("spread (start perturbation)", spread, positive=True)
    return [{"kind": "default", "index": 0}] + [
        {"kind": kind, "index": k, "seed": seed, "spread": spread} for k in range(1, count)
    ]


def _signs(start: dict, size: int) -> np.ndarray:
    if start["kind"] == "random":
        return np.random.default_rng([start["seed"], start["index"]]).standard_normal(size)
    return np.array([1.0 if (start["index"] >> j) & 1 else -1.0 for j in range(size)])


def perturbed_design(problem, start: dict):
    """The problem with its starting design perturbed by ``start`` (unchanged for the default start)."""
    if start["kind"] == "default" or not problem.design:
        return problem
    xi, spread = _signs(start, len(problem.design)), start["spread"]
    values = []
    for variable, x in zip(problem.design, xi):
        if variable.lower > 0 and np.isfinite(variable.upper):
            value = variable.start * np.exp(spread * x)
        else:
            span = variable.upper - variable.lower if np.isfinite(variable.upper - variable.lower) else 1.0
            value = variable.start + spread * span * x / 2
        values.append(float(np.clip(value, variable.lower, variable.upper)))
    return problem.with_design(values)


def perturbed_trajectory(trajectory, horizon: float, n: int, start: dict):
    """``trajectory`` (t -> (q, qd, qdd, u)) plus the sine modes of ``start`` on q (module docstring)."""
    spread, index = start["spread"], start["index"]
    if start["kind"] == "random":
        amplitudes = spread * np.random.default_rng([start["seed"], index, 1]).standard_normal((n, MODES))
    else:
        amplitudes = np.zeros((n, MODES))
        amplitudes[:, (index - 1) % MODES] = spread * (1.0 if index % 2 else -1.0)
    modes = np.arange(1, MODES + 1)[:, None]

    def at(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd, u = trajectory(t)
        w = modes * np.pi / horizon
        s, c = np.sin(w * t[None, :]), np.cos(w * t[None, :])
        return q + amplitudes @ s, qd + amplitudes @ (w * c), qdd - amplitudes @ (w**2 * s), u

    return at


def perturbed_start(problem, guess, start: dict):
    """``(problem, initial guess)`` of a start: the design perturbed (:func:`perturbed_design`) and,
    when ``guess`` is a trajectory callable, the trajectory too (:func:`perturbed_trajectory`);
    ``guess`` unchanged (None: the solve's default) otherwise."""
    if start["kind"] == "default":
        return problem, guess
    problem = perturbed_design(problem, start)
    if callable(guess):
        guess = perturbed_trajectory(guess, problem.horizon, problem.model.n, start)
    return problem, guess
