"""The points of a parameter study: the grid of problem parameters times the solve settings.

A study's grid is the Cartesian product of

* problem parameters: builder keywords of a registered example (:mod:`dynopt_lite.examples.registry`),
  each given a sequence of values (SI), e.g. ``{"displacement_limit": [0.3, 0.4, 0.5]}``; a keyword
  the example exposes on the command line (:class:`~dynopt_lite.examples.registry.Parameter`) is
  checked against its stated range, any other keyword by the example's builder;
* solve settings: formulations and grids (``nodes``);
* starts: the default start and ``starts - 1`` perturbed ones (:mod:`dynopt_lite.studies.starts`).

Each point is a :class:`Point`: JSON types only, so that it travels to a Dask worker and into the key
of its stored row unchanged.
"""

from __future__ import annotations

import inspect
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..examples import get_example

__all__ = ["Point", "parse_range", "check_parameters", "expand_grid"]


@dataclass(frozen=True)
class Point:
    """One solve of a study.

    Attributes
    ----------
    index : int
        Position in the study's table (grid order).
    problem : str
        Registered example name.
    parameters : dict
        Builder keywords of this point (SI).
    formulation, backend, solver : str
    nodes : int
        Grid points N + 1.
    start : dict
        ``{"kind": "default"}`` or a perturbed start (:func:`dynopt_lite.studies.starts.start_specs`).
    chain : int or None
        Continuation chain (None for independent points); ``link`` is the position along it.
    """

    index: int
    problem: str
    parameters: dict
    formulation: str
    backend: str
    solver: str
    nodes: int
    start: dict = field(default_factory=lambda: {"kind": "default"})
    chain: int | None = None
    link: int = 0

    @property
    def label(self) -> str:
        """A short name for progress lines, e.g. ``#3 hs, displacement_limit = 0.4``."""
        values = ", ".join(f"{k} = {v:g}" for k, v in self.parameters.items())
        start = "" if self.start["kind"] == "default" else f", start {self.start['index']}"
        return f"#{self.index} {self.formulation} {self.nodes} nodes" + (f", {values}" if values else "") + start


def parse_range(text: str) -> tuple[str, list[float]]:
    """``NAME=START:STOP:COUNT`` (COUNT evenly spaced values from START to STOP, ends included, rounded
    to 12 significant digits) or
    ``NAME=VALUE``, as ``(name, values)``; a ValueError names what is wrong."""
    if not isinstance(text, str) or "=" not in text:
        raise ValueError(f"--param must be NAME=START:STOP:COUNT or NAME=VALUE; got {text!r}")
    name, _, spec = (part.strip() for part in text.partition("="))
    if not name:
        raise ValueError(f"--param must be NAME=START:STOP:COUNT or NAME=VALUE (no name given); got {text!r}")
    parts = spec.split(":")
    if len(parts) not in (1, 3):
        raise ValueError(f"--param {name}: the range must be START:STOP:COUNT or one VALUE; got {spec!r}")
    try:
        numbers = [float(part) for part in parts[:2]]
    except ValueError:
        raise ValueError(f"--param {name}: START and STOP must be numbers; got {spec!r}") from None
    if not all(math.isfinite(value) for value in numbers):
        raise ValueError(f"--param {name}: START and STOP must be finite numbers; got {spec!r}")
    if len(parts) == 1:
        return name, numbers
    try:
        count = int(parts[2])
    except ValueError:
        raise ValueError(f"--param {name}: COUNT must be an integer >= 1; got {parts[2]!r}") from None
    if count < 1:
        raise ValueError(f"--param {name}: COUNT must be an integer >= 1; got {count}")
    if count == 1:
        return name, [numbers[0]]
    # 12 significant digits: 0.35:0.5:4 gives 0.4, not 0.39999999999999997, as typed values would be
    return name, [float(f"{v:.12g}") for v in np.linspace(numbers[0], numbers[1], count)]


def _builder_keywords(build) -> tuple[str, ...] | None:
    """The keyword names ``build`` accepts, or None when it takes ``**keywords`` (then the builder
    itself rejects unknown names)."""
    parameters = inspect.signature(build).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    return tuple(
        p.name
        for p in parameters
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    )


def check_parameters(problem: str, parameters: Mapping) -> dict:
    """The study's parameter grid as ``{name: [float, ...]}``, each name and value checked.

    Names must be numeric builder keywords of the example; values of a command-line parameter of the
    example must lie in its range. The problem is built once at the first value of each name, so
    that a builder with ``**keywords`` (the suspension's limits) rejects unknown names here."""
    example = get_example(problem)
    if not isinstance(parameters, Mapping):
        raise TypeError(f"parameters must be a mapping name -> sequence of values; got {type(parameters).__name__}")
    known = _builder_keywords(example.build)
    ranged = {p.keyword: p for p in example.parameters}
    grid = {}
    for name, values in parameters.items():
        if known is not None and name not in known:
            raise ValueError(
                f"parameter {name!r} is not a parameter of problem {problem!r}; allowed: {', '.join(known) or 'none'}"
            )
        if isinstance(values, (int, float, np.integer, np.floating)) and not isinstance(values, bool):
            values = [values]
        if isinstance(values, str) or not isinstance(values, Sequence | np.ndarray) or len(values) == 0:
            raise ValueError(f"parameter {name!r}: give a non-empty sequence of numbers; got {values!r}")
        checked = []
        for value in values:
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"parameter {name!r}: values must be real numbers; got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"parameter {name!r}: values must be finite; got {value!r}")
            checked.append(ranged[name].check(value) if name in ranged else value)
        grid[name] = checked
    if known is None and grid:
        try:
            example.build(**{name: values[0] for name, values in grid.items()})
        except (TypeError, ValueError) as err:
            raise ValueError(f"problem {problem!r}: {err}") from None
    return grid


def expand_grid(
    problem: str,
    grid: Mapping[str, list[float]],
    formulations: Sequence[str],
    nodes: Sequence[int],
    backend: str,
    solvers: Mapping[str, str],
    starts: Sequence[dict],
    continuation: str | None = None,
) -> list[Point]:
    """Every point of the study, in table order (formulation, grid, start, then the parameters in
    the order given, the last varying fastest). With ``continuation`` (one of the grid's names) the
    points that differ only in that parameter form one chain, ordered as its values are given."""
    if continuation is not None and continuation not in grid:
        raise ValueError(
            f"continuation: {continuation!r} is not a parameter of the study; allowed: {', '.join(grid) or 'none'}"
        )
    names = list(grid)
    if continuation is not None:
        names = [n for n in names if n != continuation] + [continuation]
    points, chains = [], {}
    for formulation, grid_nodes, start in itertools.product(formulations, nodes, starts):
        for values in itertools.product(*(grid[n] for n in names)):
            given = dict(zip(names, values))
            parameters = {n: given[n] for n in grid}  # in the order the study gave
            chain, link = None, 0
            if continuation is not None:
                fixed = (formulation, grid_nodes, start.get("index", 0), *(parameters[n] for n in names[:-1]))
                chain = chains.setdefault(fixed, len(chains))
                link = grid[continuation].index(parameters[continuation])
            points.append(
                Point(
                    index=len(points),
                    problem=problem,
                    parameters=parameters,
                    formulation=formulation,
                    backend=backend,
                    solver=solvers[formulation],
                    nodes=int(grid_nodes),
                    start=dict(start),
                    chain=chain,
                    link=link,
                )
            )
    return points
