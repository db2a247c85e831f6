"""Lagrange multipliers and iteration histories in the problem's own units.

The solvers see the scaled NLP of :mod:`dynopt_lite.nlp`,

    minimize  s_f f(z)   subject to   lbg s_g <= s_g g(z) <= ubg s_g,   lbz <= z <= ubz,   z = s_z y,

and every backend returns its multipliers ``(lam_y, lam_g)`` of that scaled problem in one
convention (CasADi's, :class:`dynopt_lite.solvers.RawResult`): stationarity of
s_f f + lam_g . (s_g g) + lam_y . y. Dividing the scaled stationarity condition by s_f s_z gives the
stationarity of the unscaled Lagrangian

    L(z) = f(z) + sum_i mu_i g_i(z) + sum_j nu_j z_j,     mu = s_g lam_g / s_f,   nu = lam_y / (s_f s_z),

so mu and nu are in cost units per unit of their constraint or variable: the sign convention of
:attr:`dynopt_lite.results.Solution.multipliers`. The histories' objectives are divided by s_f likewise;
their infeasibilities stay in the solver's own (scaled) measure.
"""

from __future__ import annotations

import numpy as np

#: prefix of the keys of variable-bound multipliers: ``"bounds:" + block name`` (e.g. "bounds:design")
BOUNDS_PREFIX = "bounds:"


def unscaled_multipliers(multipliers, groups, blocks, s_z, s_g, s_f) -> dict:
    """Per-group multipliers mu and per-block bound multipliers nu in the problem's units.

    Parameters
    ----------
    multipliers : (lam_y (n_z,), lam_g (n_g,)) or None
        The scaled NLP's multipliers in the convention of :class:`~dynopt_lite.solvers.RawResult`.
    groups : list of ConstraintGroup
        Named constraint rows (``name``, ``slice``).
    blocks : mapping name -> object with ``slice``, ``lower``, ``upper``
        Named blocks of the decision vector; a block gets a ``"bounds:<name>"`` entry when any of
        its bounds is finite.
    s_z, s_g, s_f : arrays (n_z,), (n_g,) and float
        The NLP's scaling.

    Returns
    -------
    dict
        Group name -> mu of its rows (flat, in the group's row order); ``"bounds:<block>"`` -> nu of
        the block's entries (flat, column by column). Empty when the backend gave no multipliers.
    """
    if multipliers is None:
        return {}
    lam_y, lam_g = (np.asarray(m, dtype=float).ravel() for m in multipliers)
    mu = lam_g * np.asarray(s_g, dtype=float) / s_f
    nu = lam_y / (s_f * np.asarray(s_z, dtype=float))
    out = {group.name: mu[group.slice].copy() for group in groups}
    for name, block in blocks.items():
        if np.any(np.isfinite(block.lower)) or np.any(np.isfinite(block.upper)):
            out[BOUNDS_PREFIX + name] = nu[block.slice].copy()
    return out


def unscaled_history(history, s_f) -> list[dict]:
    """The solver's iteration history with its objective in the problem's units (divided by s_f)."""
    if not history:
        return []
    out = []
    for entry in history:
        entry = {
            key: (
                float(value)
                if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
                else value
            )
            for key, value in entry.items()
        }
        if entry.get("objective") is not None:
            entry["objective"] = entry["objective"] / s_f
        entry["iteration"] = int(entry["iteration"])
        out.append(entry)
    return out


def kkt_outputs(nlp, raw) -> dict:
    """``multipliers`` and ``history`` of a Solution built from an NLP and a backend's RawResult."""
    return {
        "multipliers": unscaled_multipliers(
            raw.multipliers, nlp.transcription.groups, nlp.layout.blocks, nlp.s_z, nlp.s_g, nlp.s_f
        ),
        "history": unscaled_history(getattr(raw, "history", None), nlp.s_f),
    }


def multiplier_sum(solution, group: str, side: str = "both") -> float:
    """Sum of |mu| over the rows of a group: |dJ*/d limit| when one number shifts all its active bounds.

    ``side``: "upper" (rows at their upper bound, mu > 0), "lower" (mu < 0) or "both"."""
    if group not in solution.multipliers:
        raise ValueError(f"group {group!r} has no multipliers; allowed: {', '.join(solution.multipliers)}")
    mu = np.asarray(solution.multipliers[group])
    if side == "upper":
        mu = mu[mu > 0]
    elif side == "lower":
        mu = mu[mu < 0]
    elif side != "both":
        raise ValueError(f"side must be 'upper', 'lower' or 'both'; got {side!r}")
    return float(np.sum(np.abs(mu)))
