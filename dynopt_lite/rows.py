"""One row of the comparison table: a frozen :class:`Row` per solve, and the verdict on its re-simulation.

A row holds, in JSON types and SI units,

    problem, parameters, formulation, backend, solver, nodes, status, success, cost, design
    (name -> SI value), iterations, wall_time_s, build_time_s, n_variables, n_equality, n_inequality,
    jac_nnz, message, verification, diagnostics, formulation_options, the example's extra entries,
    verified, verification_reason

and :meth:`Row.to_json` lays them out in that order (``formulation_options`` only when some were
given; the extra entries are the example's ``extra_row_keys``, ``horizon_s`` and
``horizon_hamiltonian`` for a free horizon, and whatever else its verification adds).
:meth:`Row.from_solution` makes the row of a finished solve, :meth:`Row.from_error` the row of a
solve that raised, :meth:`Row.from_json` reads a stored one back (unknown keys become extra
entries). A Row is also a read-only mapping over its JSON keys, so code reads a typed row and a row
loaded from a JSON table alike (``row["cost"]``).

* ``verification`` is the a-posteriori check of :meth:`Solution.verify`: the optimal design (and
  forces) re-simulated with a tight-tolerance integrator, its true peak and the worst violation of
  each constraint group between the grid points (0 when satisfied). A registered example may give its
  own check instead (its record's ``verification``, e.g. the arm's windowed re-simulation).
* ``verified`` is the verdict of :meth:`Solution.verify` (:mod:`dynopt_lite.verdict`): False when a
  constraint group, a boundary condition or the cost of the re-simulation misses by more than
  :data:`VERIFICATION_TOLERANCE` of its scale (a grid too coarse for the dynamics, say), True when
  none does, None when not re-simulated; ``verification_reason`` says which, by how much and when.
* ``diagnostics`` lists, for a failed solve, the worst-violated constraint groups at the grid points:
  ``[{"group", "time_s", "violation"}]`` (SI; time None for untimed groups), largest first
  (:func:`diagnostics_entry`; empty for a successful solve).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import traceback
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .examples import example_of
from .verdict import VERIFICATION_TOLERANCE, judge_limits

#: Keys of every row, in table order (besides ``problem``, ``parameters``, ``message``, ``build_time_s``,
#: ``diagnostics``, ``verified`` and ``verification_reason``).
ROW_KEYS = (
    "formulation",
    "backend",
    "solver",
    "nodes",
    "status",
    "success",
    "cost",
    "design",
    "iterations",
    "wall_time_s",
    "n_variables",
    "n_equality",
    "n_inequality",
    "jac_nnz",
    "verification",
)

__all__ = [
    "ROW_KEYS",
    "VERIFICATION_TOLERANCE",
    "Row",
    "verification_entry",
    "judge_verification",
    "diagnostics_entry",
]


def json_number(value) -> float | None:
    """A float for JSON, None when missing or not finite (JSON has no NaN)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _count(value) -> int | None:
    return int(value) if value is not None else None


def verification_entry(solution, peak_key: str = "peak") -> dict:
    """The a-posteriori check of a Solution as JSON types: ``{peak_key: true peak, "max_violation":
    {group: worst violation (SI, 0 when satisfied)}}`` for the problem's path, design, peak and
    boundary-condition groups (the initial state, which the re-simulation imposes, left out)."""
    check = solution.verify()
    violations = {name: json_number(value) for name, value in check.max_violation.items() if name != "initial_state"}
    return {peak_key: json_number(check.peak), "max_violation": violations}


def judge_verification(
    verification: Mapping | None, limits: Mapping | None, tolerance: float = VERIFICATION_TOLERANCE
) -> tuple[bool | None, str]:
    """The verdict of :mod:`dynopt_lite.verdict` on a row's reported numbers: ``(verified, reason)``.

    ``verified`` is False when a group of ``limits`` (group -> limit, SI) has a re-simulated violation
    above ``tolerance`` times its limit, True when none has, None when there is nothing to judge (no
    limits or no verification). ``reason`` names the worst group and its violation in per cent of
    its limit. (A row's own ``verified`` comes from :meth:`Solution.verify`, which judges boundary
    conditions and the cost as well.)"""
    if not verification:
        return None, "not re-simulated"
    if not limits:
        return None, "no group limits to judge the re-simulation against"
    return judge_limits(verification.get("max_violation") or {}, limits, tolerance)


def diagnostics_entry(solution, count: int = 5) -> list[dict]:
    """The worst-violated constraint groups at the grid points of a failed solve, as JSON types:
    up to ``count`` entries ``{"group", "time_s", "violation"}`` (SI units of the group; ``time_s``
    None for untimed groups such as boundary conditions), largest first, from
    :meth:`Solution.worst_violations` (the grid check of :mod:`dynopt_lite.feasibility`). Empty for a
    successful solve; round-off amounts (:data:`dynopt_lite.feasibility.NEGLIGIBLE_VIOLATION`) are left
    out by ``worst_violations``, the rule of the failure messages."""
    if solution.success:
        return []
    return [
        {"group": str(group), "time_s": json_number(time_s), "violation": json_number(amount)}
        for group, amount, time_s in solution.worst_violations(count)
    ]


@dataclass(frozen=True, eq=False)
class Row(Mapping):
    """One solve of a comparison (see the module docstring for the entries; SI units).

    ``extras`` holds the example's own entries (e.g. the arm's ``final_grip_position``) in their
    order; ``formulation_options`` the options the formulation was built with (empty: the defaults).
    Equality is that of the JSON mappings, so a Row equals the dict it was read from.
    """

    problem: str | None
    formulation: str
    backend: str
    solver: str
    nodes: int
    status: str
    success: bool
    parameters: dict = field(default_factory=dict)
    cost: float | None = None
    design: dict = field(default_factory=dict)
    iterations: int | None = None
    wall_time_s: float | None = None
    build_time_s: float | None = None
    n_variables: int | None = None
    n_equality: int | None = None
    n_inequality: int | None = None
    jac_nnz: int | None = None
    message: str = ""
    verification: dict | None = None
    diagnostics: list = field(default_factory=list)
    formulation_options: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)
    verified: bool | None = None
    verification_reason: str = "not re-simulated"

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_solution(
        cls, solution, problem_name: str | None = None, verify: bool = True, parameters: Mapping | None = None
    ) -> Row:
        """The row of a Solution: its stats, design and, with ``verify``, the re-simulation (the
        registered example's own check entries when it has them) and the verdict of
        :meth:`Solution.verify`. A re-simulation that raises is reported in ``message`` and gives
        ``verified = False``."""
        stats = solution.stats
        example = example_of(problem_name) if problem_name is not None else example_of(solution.problem)
        if problem_name is None:
            problem_name = example.name if example is not None else getattr(solution.problem, "name", None)
        row = cls(
            problem=problem_name,
            parameters=dict(parameters or {}),
            formulation=solution.formulation,
            backend=solution.backend,
            solver=solution.solver,
            nodes=int(solution.nodes),
            status=str(solution.status),
            success=bool(solution.success),
            cost=json_number(solution.cost),
            design={k: json_number(v) for k, v in solution.design.items()},
            iterations=_count(stats.get("iterations")),
            wall_time_s=json_number(stats.get("wall_time_s")),
            build_time_s=json_number(stats.get("build_time_s")),
            n_variables=int(stats["n_variables"]),
            n_equality=int(stats["n_equality"]),
            n_inequality=int(stats["n_inequality"]),
            jac_nnz=int(stats["jac_nnz"]),
            message=str(solution.message),
            diagnostics=diagnostics_entry(solution),
            formulation_options=dict(solution.formulation_options or {}),
            extras={
                **dict.fromkeys(example.extra_row_keys if example is not None else ()),
                **({"mesh_refinement": solution.refinement.to_json()} if solution.refinement is not None else {}),
                **{key: json_number(stats[key]) for key in ("horizon_s", "horizon_hamiltonian") if key in stats},
            },
        )
        return row._verified(solution, example) if verify else row

    def _verified(self, solution, example) -> Row:
        """This row with the re-simulation of ``solution`` and its verdict."""
        entries, message = {}, self.message
        try:
            if example is not None and example.verification is not None:
                entries = dict(example.verification(solution))
            else:
                entries = {"verification": verification_entry(solution, example.peak_key if example else "peak")}
            check = solution.verify()
            verified, reason = check.verified, check.reason
        except Exception as err:  # noqa: BLE001 - a failed re-simulation is reported, not raised
            message += f"; verification failed: {type(err).__name__}: {err}"
            verified, reason = False, f"the re-simulation failed: {type(err).__name__}: {err}"
        extras = {**self.extras, **{k: v for k, v in entries.items() if k not in _FIELDS}}
        return dataclasses.replace(
            self,
            message=message,
            verification=entries.get("verification", self.verification),
            extras=extras,
            verified=verified,
            verification_reason=reason,
        )

    @classmethod
    def from_error(
        cls,
        err: BaseException,
        problem_name: str | None,
        formulation: str,
        backend: str,
        solver: str,
        nodes: int,
        parameters: Mapping | None = None,
    ) -> Row:
        """The row of a solve that raised ``err``: status ``"error"``, a message naming the exception
        and the file and line it came from, nothing measured."""
        where = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
        location = f" ({Path(where.filename).name}:{where.lineno})" if where else ""
        example = example_of(problem_name) if problem_name is not None else None
        return cls(
            problem=problem_name,
            parameters=dict(parameters or {}),
            formulation=formulation,
            backend=backend,
            solver=solver,
            nodes=nodes,
            status="error",
            success=False,
            message=f"{type(err).__name__}: {err}{location}",
            extras=dict.fromkeys(example.extra_row_keys if example is not None else ()),
            verification_reason="not re-simulated (the solve raised)",
        )

    @classmethod
    def from_json(cls, data: Mapping) -> Row:
        """The row stored as ``data`` (a mapping of :meth:`to_json`); keys that are not fields of a
        row become extra entries, in their order."""
        if isinstance(data, Row):
            return data
        if not isinstance(data, Mapping):
            raise TypeError(f"row: expected a mapping of a stored row; got {type(data).__name__}")
        missing = [key for key in ("formulation", "backend", "solver", "nodes", "status", "success") if key not in data]
        if missing:
            raise ValueError(f"row: a stored row needs the keys {', '.join(missing)}; got {', '.join(map(str, data))}")
        known = {key: data[key] for key in _FIELDS if key in data and key != "extras"}
        for key in ("parameters", "design", "formulation_options"):
            known[key] = dict(known.get(key) or {})
        known["diagnostics"] = list(known.get("diagnostics") or [])
        known.setdefault("problem", None)
        return cls(**known, extras={key: value for key, value in data.items() if key not in _FIELDS})

    # -- the JSON layout --------------------------------------------------------------------------
    def to_json(self) -> dict:
        """The row as a new dict of JSON types (a deep copy: changing it leaves the row as it is),
        keys in the order of the module docstring."""
        return copy.deepcopy({key: self[key] for key in self._keys()})

    def _keys(self) -> list[str]:
        keys = list(_LEADING) + (["formulation_options"] if self.formulation_options else [])
        return keys + list(self.extras) + ["verified", "verification_reason"]

    def __getitem__(self, key: str):
        if key in self.extras:
            return self.extras[key]
        if key in _FIELDS and key != "extras" and (key != "formulation_options" or self.formulation_options):
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def __repr__(self) -> str:
        cost = "-" if self.cost is None else f"{self.cost:.6g}"
        return (
            f"Row({self.formulation} on {self.backend} ({self.solver}), {self.nodes} nodes: {self.status}, "
            f"cost {cost}, verified {self.verified})"
        )


_FIELDS = tuple(f.name for f in dataclasses.fields(Row))
#: The keys :meth:`Row.to_json` writes first, in order.
_LEADING = (
    "problem",
    "parameters",
    "formulation",
    "backend",
    "solver",
    "nodes",
    "status",
    "success",
    "cost",
    "design",
    "iterations",
    "wall_time_s",
    "build_time_s",
    "n_variables",
    "n_equality",
    "n_inequality",
    "jac_nnz",
    "message",
    "verification",
    "diagnostics",
)
