"""The report's formulations, one module each, selected by name.

| name         | module        | report section | variables                         | order (q at nodes) |
|--------------|---------------|----------------|-----------------------------------|--------------------|
| conventional | conventional  | 4              | design only (Newmark inside)      | 2                  |
| tr           | tr            | 5.1            | q, qd at nodes                    | 2                  |
| hs           | hs            | 5.2            | q, qd at nodes and midpoints      | 4                  |
| cd           | cd            | 6.1            | q at nodes (+ 2 fictitious)       | 2                  |
| newmark      | newmark       | 6.2            | q, qd, qdd at nodes               | 2                  |
| hermite      | hermite       | 6.3            | q, qd at nodes (cubic Hermite)    | see module         |
| spline       | spline        | 6.4            | cubic B-spline control points     | see module         |

Everything outside this package that needs to know something about a formulation asks one of the
functions below; nothing outside it asks which formulation it holds.
"""
from __future__ import annotations

from importlib import import_module

from ..validation import check_choice

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
_CLASSES = {"tr": "TR", "hs": "HS", "cd": "CD", "newmark": "Newmark", "hermite": "Hermite",
            "spline": "Spline"}
SIMULTANEOUS = tuple(_CLASSES)


def get_formulation(name: str):
    """The Transcription class of the simultaneous formulation ``name``."""
    check_choice("formulation", name, SIMULTANEOUS)
    return getattr(import_module(f"{__name__}.{name}"), _CLASSES[name])


def applicable_formulations(problem) -> list[str]:
    """The formulations that can solve ``problem``: all seven, without the conventional one when the
    problem has no design variables (it optimizes design variables only)."""
    return [f for f in FORMULATIONS if f in SIMULTANEOUS or problem.design_names]


def default_solver(formulation: str, backend: str) -> str:
    """The solver ``solve`` uses when none is given (one rule for every formulation).

    CasADi: IPOPT. SciPy: ``trust-constr`` when the formulation provides exact Lagrangian Hessians
    (every simultaneous formulation), otherwise ``slsqp`` (the conventional formulation: few
    variables and no exact Hessian, where trust-constr would need a quasi-Newton update).
    """
    from ..solvers import DEFAULT_SOLVER, SOLVERS
    check_choice("formulation", formulation, FORMULATIONS)
    check_choice("backend", backend, SOLVERS)
    if backend == "scipy" and formulation not in SIMULTANEOUS:
        return "slsqp"
    return DEFAULT_SOLVER[backend]


def jacobian_structure(problem, formulation: str, nodes: int):
    """The constraint Jacobian pattern of a formulation and its labelled blocks.

    Returns ``(pattern, (row_groups, column_blocks))``: a sparse boolean matrix and lists of
    (name, start, stop). Simultaneous formulations: the NLP's pattern and
    ``transcription.jacobian_blocks()``. Conventional: its Jacobian with respect to (design, beta) is
    dense (every response depends on every design variable), so the pattern is full.
    """
    import numpy as np
    import scipy.sparse as sp

    check_choice("formulation", formulation, FORMULATIONS)
    if formulation not in SIMULTANEOUS:
        from .conventional import Conventional
        conv = Conventional(problem, nodes)
        rows = [(g.name, g.start, g.start + g.size) for g in conv.functions.groups if g.size]
        cols = [("design", 0, conv.nb)] + ([("peak", conv.nb, conv.nb + 1)] if conv.has_peak else [])
        return sp.csr_matrix(np.ones((conv.n_g, conv.nz), dtype=bool)), (rows, cols)
    from ..nlp import NLP
    transcription = get_formulation(formulation)(problem, nodes)
    z0 = transcription.layout.pack({"design": problem.design_start()})
    nlp = NLP(transcription, z0, scaling=False)
    return nlp.constraint_jacobian_pattern(), transcription.jacobian_blocks()
