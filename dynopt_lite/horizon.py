"""The free final time of a solved problem: T and its multiplier (the transversality condition).

With the horizon T a decision variable, the stationarity of the NLP's Lagrangian in T reads

    w + dL_rest/dT + nu_T = 0,      L_rest = f_rest(z) + sum_i mu_i g_i(z),

w the weight of T in the cost (``Cost(time=w)``), f_rest the rest of the cost, mu the constraint
multipliers and nu_T the multiplier of T's bounds (zero when they are inactive). dL_rest/dT is the
sensitivity dJ*/dT of the fixed-horizon problem's optimal cost (rest) to its horizon, the discrete
counterpart of the Hamiltonian at the final time, H(T) = L + lambda^T f at t = T: the transversality
condition of a free final time is H(T) = -w when the bounds of T are inactive, so for minimum time
(``Cost(time=1.0)``) H(T) = -1. :func:`horizon_stats` evaluates dL_rest/dT from the solver's
multipliers by one complex step in T (exact to round-off), independently of nu_T: together with
nu_T it shows how well the solver satisfied the condition.
"""

from __future__ import annotations

import numpy as np

COMPLEX_STEP = 1e-30


def horizon_stats(transcription, nlp, raw, z) -> dict:
    """``Solution.stats`` entries of a free horizon: ``horizon_s`` (T, s) and ``horizon_hamiltonian``
    (dL_rest/dT, cost units per s: the Hamiltonian at T, -w at an interior optimum; None without
    multipliers). Empty for a fixed horizon."""
    if transcription.free_horizon is None:
        return {}
    index = transcription.layout.blocks["horizon"].start
    T = float(np.real(z[index]))
    stats = {"horizon_s": T, "horizon_hamiltonian": None}
    if raw.multipliers is None:
        return stats
    mu = np.asarray(raw.multipliers[1], dtype=float).ravel() * np.asarray(nlp.s_g, dtype=float) / nlp.s_f
    stepped = np.asarray(z, dtype=complex)
    stepped[index] += 1j * COMPLEX_STEP
    cost_terms, g = transcription.evaluate(stepped)
    cost = transcription.problem.cost
    weight = cost.time if cost is not None else 0.0
    rest = np.sum(np.asarray(cost_terms)) - weight * stepped[index] + mu @ np.ravel(np.asarray(g))
    stats["horizon_hamiltonian"] = float(np.imag(rest) / COMPLEX_STEP)
    return stats
