"""The registry of worked examples: one :class:`Example` record per example, read by the comparison
harness (:mod:`dynopt_lite.compare`), the report (:mod:`dynopt_lite.report`) and the command line.

A record says everything those layers need to know about an example, so that none of them holds a
table of its own:

* how to build the problem (``build(**parameters)``) and the exact ``problem_name`` of the Problems it
  builds, by which a Problem built directly (``lifting_problem(load_mass=5)``) is recognised;
* the default grid, the initial guess (one kind: ``initial_guess(problem)`` returns a callable
  t -> (q, qd, qdd, u), as :func:`dynopt_lite.solve` accepts), formulation and solver options;
* the a-posteriori check of a solution as row entries (``verification``), the row keys it adds, the
  verification entry, units and footnote of the table, and the group limits that the per-cent
  column of the table is measured against (a row's ``verified`` verdict is
  :meth:`dynopt_lite.Solution.verify`'s);
* the command-line parameters: builder keyword, flag, SI unit, default and allowed range.

Adding an example is one module that defines its record and one :func:`register` line (see
``dynopt_lite/examples/__init__.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from ..problem import Problem
from ..validation import check_choice


@dataclass(frozen=True)
class Parameter:
    """A builder keyword that the command line exposes as a flag.

    Parameters
    ----------
    keyword : str
        Keyword of the example's ``build``.
    flag : str
        Command-line flag, e.g. ``"--load"``.
    unit : str
        SI unit of the value, e.g. ``"kg"``.
    default : float
        The builder's default, SI.
    lower, upper : float
        Allowed range (closed interval), SI.
    help : str
        One line for ``--help``.
    words : tuple of str
        Words the builder takes besides a number (e.g. ``("free",)`` for the gait's free step).
    """

    keyword: str
    flag: str
    unit: str
    default: float
    lower: float
    upper: float
    help: str = ""
    words: tuple[str, ...] = ()

    def __post_init__(self):
        if not self.flag.startswith("--"):
            raise ValueError(f"parameter {self.keyword}: flag must start with '--'; got {self.flag!r}")
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower <= self.default <= self.upper):
            raise ValueError(
                f"parameter {self.keyword}: need finite lower <= default <= upper; got "
                f"{self.lower!r}, {self.default!r}, {self.upper!r}"
            )

    @property
    def allowed(self) -> str:
        """The allowed values in words, e.g. ``"a number from 0 to 10 kg"``."""
        words = "".join(f" or {word!r}" for word in self.words)
        return f"a number from {self.lower:g} to {self.upper:g} {self.unit}{words}"

    def check(self, value: float) -> float:
        """``value`` as a float (or one of ``words``), or an error naming the keyword, the unit and the
        allowed range."""
        if isinstance(value, str) and value in self.words:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{self.keyword} must be {self.allowed}; got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value) or not self.lower <= value <= self.upper:
            raise ValueError(f"{self.keyword} must be {self.allowed}; got {value!r}")
        return value


@dataclass(frozen=True, eq=False)
class Example:
    """One worked example as the harness, the report and the command line see it.

    Parameters
    ----------
    name : str
        Registry name (the command line's problem argument), e.g. ``"suspension"``.
    build : callable(**parameters) -> Problem
    problem_name : str
        The ``Problem.name`` of every Problem that ``build`` returns (how a Problem is recognised).
    default_nodes : int
        Default number of grid points N + 1.
    description : str
        One line for ``dynopt-lite list``.
    initial_guess : callable(problem) -> callable t -> (q, qd, qdd, u), optional
        The starting trajectory of every solve (default: :func:`dynopt_lite.solve`'s own).
    formulation_options : mapping formulation -> options
    solver_options : mapping solver -> options, optional
        Replaces the harness's :data:`dynopt_lite.compare.SOLVER_OPTIONS` for this example.
    formulation_solver_options : mapping formulation -> (mapping solver -> options)
        Solver options of one formulation on this example, merged over ``solver_options`` (an
        iteration cap where a formulation is known not to converge from the example's start).
    verification : callable(solution) -> dict, optional
        Row entries of the a-posteriori check, ``verification`` included (default: the harness's
        :func:`dynopt_lite.compare.verification_entry` with ``peak_key``).
    peak_key : str
        Name of the true peak in the default verification (e.g. ``"peak_seat_acceleration"``).
    table_key : str, optional
        The verification entry the table shows (default ``peak_key``).
    extra_row_keys : tuple of str
        Row keys that every row of the example carries besides the harness's (None when not computed).
    table_note : str
        Footnote of the table (units of the cost and the checks).
    group_limits : callable(problem) -> {group: limit, SI}, optional
        Limits of the constraint groups for the table's per-cent column (the ``verified`` verdict
        of a row comes from :meth:`dynopt_lite.Solution.verify`, for every problem). None: no column.
    parameters : tuple of Parameter
        Builder keywords exposed on the command line.
    cost_unit, table_unit : str
        SI units of the cost and of the verification entry the table shows (the header of the
        notebook's table; "" when unknown).
    """

    name: str
    build: Callable[..., Problem]
    problem_name: str
    default_nodes: int
    description: str = ""
    initial_guess: Callable[[Problem], Callable] | None = None
    formulation_options: Mapping[str, Mapping] = field(default_factory=dict)
    solver_options: Mapping[str, Mapping] | None = None
    formulation_solver_options: Mapping[str, Mapping[str, Mapping]] = field(default_factory=dict)
    verification: Callable[[object], dict] | None = None
    peak_key: str = "peak"
    table_key: str | None = None
    extra_row_keys: tuple[str, ...] = ()
    table_note: str = ""
    group_limits: Callable[[Problem], dict] | None = None
    parameters: tuple[Parameter, ...] = ()
    cost_unit: str = ""
    table_unit: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or self.name.strip() != self.name:
            raise ValueError(f"example name must be a non-empty str without spaces at the ends; got {self.name!r}")
        if not callable(self.build):
            raise TypeError(f"example {self.name}: build must be callable; got {type(self.build).__name__}")
        if isinstance(self.default_nodes, bool) or not isinstance(self.default_nodes, int) or self.default_nodes < 3:
            raise ValueError(f"example {self.name}: default_nodes must be an integer >= 3; got {self.default_nodes!r}")
        keywords = [p.keyword for p in self.parameters]
        if len(set(keywords)) != len(keywords):
            raise ValueError(f"example {self.name}: parameter keywords repeat: {keywords}")

    @property
    def shown_key(self) -> str:
        """The verification entry of the table (``table_key``, else ``peak_key``)."""
        return self.table_key or self.peak_key

    def parameter_values(self, given: Mapping | None = None) -> dict:
        """Every command-line parameter's value (defaults filled in), each checked against its range."""
        given = dict(given or {})
        known = {p.keyword: p for p in self.parameters}
        unknown = sorted(set(given) - set(known))
        if unknown:
            raise ValueError(
                f"example {self.name}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
                f"allowed: {', '.join(known) or 'none'}"
            )
        return {key: p.check(given[key]) if key in given else float(p.default) for key, p in known.items()}


#: The registered examples, by name, in registration order.
EXAMPLES: dict[str, Example] = {}


def register(example: Example) -> Example:
    """Add ``example`` to :data:`EXAMPLES` (its name and problem name must be new); returns it."""
    if not isinstance(example, Example):
        raise TypeError(f"register: expected an Example; got {type(example).__name__}")
    if example.name in EXAMPLES:
        raise ValueError(f"register: an example named {example.name!r} is already registered")
    taken = next((e.name for e in EXAMPLES.values() if e.problem_name == example.problem_name), None)
    if taken is not None:
        raise ValueError(f"register: problem name {example.problem_name!r} already belongs to example {taken!r}")
    EXAMPLES[example.name] = example
    return example


def unregister(name: str) -> Example:
    """Remove the example ``name`` from :data:`EXAMPLES` (e.g. at the end of a test); returns it."""
    check_choice("example", name, EXAMPLES)
    return EXAMPLES.pop(name)


def get_example(name: str) -> Example:
    """The registered example ``name`` (a ValueError listing the registered names otherwise)."""
    check_choice("problem", name, EXAMPLES)
    return EXAMPLES[name]


def example_of(problem) -> Example | None:
    """The example of a registry name or of a Problem (by its exact ``name``), or None."""
    if isinstance(problem, str):
        return EXAMPLES.get(problem)
    name = getattr(problem, "name", None)
    return next((e for e in EXAMPLES.values() if e.problem_name == name), None)
