"""The report's formulations, one module each, selected by name.

| name         | module        | report section | variables                         | order (q at nodes) |
|--------------|---------------|----------------|-----------------------------------|--------------------|
| conventional | conventional  | 4              | design, forces, free start (Newmark inside) | 2        |
| tr           | tr            | 5.1            | q, qd at nodes                    | 2                  |
| hs           | hs            | 5.2            | q, qd at nodes and midpoints      | 4                  |
| cd           | cd            | 6.1            | q at nodes (+ 2 fictitious)       | 2                  |
| newmark      | newmark       | 6.2            | q, qd, qdd at nodes               | 2                  |
| hermite      | hermite       | 6.3            | q, qd at nodes (cubic Hermite)    | see module         |
| spline       | spline        | 6.4            | cubic B-spline control points     | see module         |

Everything outside this package that needs to know something about a formulation asks one of the
functions below or the formulation's registry entry (:func:`formulation_entry`); nothing outside it
asks which formulation it holds.

The registry entry of a formulation is its class, a :class:`~dynopt_lite.formulations.base.Transcription`
subclass: the nested one (:class:`~dynopt_lite.formulations.conventional.Conventional`) too, with no
trajectory blocks and no defect rows (its node values are the Newmark recursion's). Every entry offers

* class attributes ``exact_hessian`` (the SciPy path can use exact Lagrangian Hessians),
  ``trajectory_guess`` (a trajectory can start it; otherwise only a design can), ``simultaneous``
  (the state is a variable and the equations of motion are defect rows: it can be transcribed and
  simulated as a square system), ``step_map_formulation`` (the formulation whose one-step map is its
  stability, None: its own),
  ``resolution_limit`` (the largest h omega_max that resolves the model's fastest mode) and
  ``memory_per_grid_scalar`` (bytes per variable or row of the build, per backend);
* class methods ``applies_to(problem)``, ``solver_defaults(backend, solver)`` (option defaults under
  the caller's options), ``grid_size(problem, nodes, **options)`` (scalar unknowns and rows of the
  symbolic build, for the memory estimate) and ``stored_interpolant(solution, problem)``;
* built as ``entry(problem, nodes, **options)`` (the options are the constructor's keyword
  arguments): ``initial_guess(trajectory, design)`` (the starting decision vector),
  ``make_nlp(z0, scaling, parameters)`` (the NLP-like object the backends solve), and what the Solution builder
  reads: ``name``, ``nodes``, ``t``, ``layout`` (blocks ``design`` and, with a peak cost, ``peak``),
  ``groups``, ``numeric_node_values(z)``, ``interpolant(z)``, ``solution_stats()``, and
  ``jacobian_structure()``.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from importlib import import_module

from ..validation import check_choice, check_keys

FORMULATIONS = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
_CLASSES = {
    "conventional": "Conventional",
    "tr": "TR",
    "hs": "HS",
    "cd": "CD",
    "newmark": "Newmark",
    "hermite": "Hermite",
    "spline": "Spline",
}
SIMULTANEOUS = tuple(name for name in FORMULATIONS if name != "conventional")
#: constructor parameters of an entry that are not its options
_NOT_OPTIONS = {"self", "problem", "nodes"}


def formulation_entry(name: str):
    """The registry entry (class) of formulation ``name`` (see the module docstring)."""
    check_choice("formulation", name, FORMULATIONS)
    return getattr(import_module(f"{__name__}.{name}"), _CLASSES[name])


def formulations_with(capability: str) -> tuple[str, ...]:
    """The formulations whose registry entry has the capability ``capability`` (a true class
    attribute such as ``"simultaneous"`` or ``"trajectory_guess"``), in table order."""
    return tuple(name for name in FORMULATIONS if getattr(formulation_entry(name), capability))


def step_map_formulation(name: str) -> str:
    """The formulation whose one-step map on the free oscillator is the stability of formulation
    ``name`` (itself for a simultaneous formulation; the integrator of the nested one)."""
    return formulation_entry(name).step_map_formulation or name


def check_formulation_options(formulation: str, options) -> dict:
    """``options`` as a dict, if a mapping holding only options of ``formulation`` (None: {})."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"formulation_options must be a mapping (dict) of option name to value; got "
            f"{type(options).__name__} {options!r}"
        )
    check_keys("formulation option", options, option_names(formulation), f" of formulation {formulation!r}")
    return dict(options)


def get_formulation(name: str):
    """The Transcription class of the simultaneous formulation ``name``."""
    check_choice("formulation", name, SIMULTANEOUS)
    return formulation_entry(name)


def option_names(name: str) -> tuple[str, ...]:
    """The options formulation ``name`` takes (``formulation_options`` keys): its entry's constructor
    keyword arguments."""
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return tuple(
        p.name
        for p in inspect.signature(formulation_entry(name).__init__).parameters.values()
        if p.kind in kinds and p.name not in _NOT_OPTIONS
    )


def applicable_formulations(problem) -> list[str]:
    """The formulations that can solve ``problem`` (all seven, without the conventional one when the
    problem has nothing it can optimize: no design variable, no force and a given initial state;
    only the simultaneous ones for a free horizon)."""
    free = getattr(problem, "free_horizon", None) is not None
    return [
        f
        for f in FORMULATIONS
        if formulation_entry(f).applies_to(problem) and (not free or formulation_entry(f).simultaneous)
    ]


def default_solver(formulation: str, backend: str) -> str:
    """The solver ``solve`` uses when none is given (one rule for every formulation).

    CasADi: IPOPT. SciPy: ``trust-constr`` when the formulation provides exact Lagrangian Hessians
    (every simultaneous formulation), otherwise ``slsqp`` (the conventional formulation: few
    variables and no exact Hessian, where trust-constr would need a quasi-Newton update).
    """
    from ..solvers.registry import DEFAULT_SOLVER, SOLVERS

    entry = formulation_entry(formulation)
    check_choice("backend", backend, SOLVERS)
    if backend == "scipy" and not entry.exact_hessian:
        return "slsqp"
    return DEFAULT_SOLVER[backend]


def jacobian_structure(problem, formulation: str, nodes: int):
    """The constraint Jacobian pattern of a formulation and its labelled blocks.

    Returns ``(pattern, (row_groups, column_blocks))``: a sparse boolean matrix and lists of
    (name, start, stop), from the entry's ``jacobian_structure()`` (simultaneous formulations: the
    NLP's pattern; conventional: dense, as every response depends on every design variable).
    """
    return formulation_entry(formulation)(problem, nodes).jacobian_structure()
