"""The 5-DOF suspension design benchmark (the report's Section 8 example).

Benchmark definition: ``docs/suspension_5dof.md``; every number comes from
``data/suspension_5dof.json`` (a documented substitute parameter set, SI)::

    find      p = [k1, c1, k2, c2, k3, c3]           (N/m, N s/m; simple bounds from the data file)
    minimize  beta = max_j |zdd1(t_j)|                 peak driver acceleration, m/s^2   [peak_acceleration]
    subject   M qdd + C(p) qd + K(p) q = F(t),  q(0) = 0, qd(0) = 0         (over the bump, T = 2.5 s)
              m1 g / k1 <= 0.05 m                                                   [seat_sag]
              W_f / k2  <= 0.12 m                                                   [front_sag]
              W_r / k3  <= 0.12 m                                                   [rear_sag]
              |delta1(t_j)| <= 0.01 m                                               [seat_travel]
              |delta2(t_j)| <= 0.05 m,  |delta3(t_j)| <= 0.05 m                     [front_stroke, rear_stroke]
              |delta4(t_j)| <= (W_f + m4 g)/k4,  |delta5(t_j)| <= (W_r + m5 g)/k5   [front_tyre, rear_tyre]

at the N + 1 grid points t_j of every formulation. The starting design (k1, c1, k2, c2, k3, c3) =
(2e4, 1e3, 3e4, 2e3, 3e4, 2e3) is infeasible (seat travel and rear tyre deflection): the optimizer must
repair it.

Grid: the wheel-hop mode is near 10 Hz (omega about 66 rad/s), so grids with h above about 0.015 s
under-resolve it: at N = 100 (h = 0.025 s) TR's grid problem has no feasible point that IPOPT finds,
and the design it returns re-simulates far above the optimal peak (``tests/examples/test_suspension.py``;
benchmarks/README.md, "Suspension", has the values).
:data:`DEFAULT_NODES` is the project's default grid, chosen so that the a-posteriori re-simulation
confirms the optimum of every formulation (see the constant's comment).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..datafiles import field
from ..models.suspension import DESIGN_VARIABLES, RELATIVE_DISPLACEMENT_NAMES, Suspension
from ..problem import Cost, DesignConstraint, DesignVariable, PathConstraint, Problem
from .registry import Example

#: Default number of grid points N + 1: 401, h = T / N = 6.25 ms (omega_hop h = 0.41).
#: The coarsest measured grid on which all seven formulations agree on the optimal peak within 1.5 %
#: and the re-simulation confirms every optimum; finer grids cost more time for little change
#: (benchmarks/README.md, "The comparison harness on the suspension", has the measurements).
DEFAULT_NODES = 401

#: Limit names accepted as overrides (SI, m): the benchmark's ``limits`` entries.
LIMIT_NAMES = ("seat_travel", "suspension_stroke", "seat_sag", "front_sag", "rear_sag")
#: Model parameters accepted as overrides, besides the design variables (whose value sets the start).
ROAD_OVERRIDES = ("h", "v", "Lb", "x0")

PATH_GROUPS = RELATIVE_DISPLACEMENT_NAMES  # seat_travel, front_stroke, rear_stroke, front_tyre, rear_tyre
DESIGN_GROUPS = ("seat_sag", "front_sag", "rear_sag")
PEAK_GROUP = "peak_acceleration"
#: Every constraint-group name of the benchmark (the keys of a verification's max_violation).
CONSTRAINT_GROUPS = PATH_GROUPS + (PEAK_GROUP,) + DESIGN_GROUPS


def seat_acceleration(response):
    """Driver acceleration zdd1 at every time point, m/s^2 (the min-max cost)."""
    return response.qdd[0, :]


def _relative_displacement(model: Suspension, row: int):
    def fn(response):
        return model.relative_displacements(response.t, response.q, response.p)[row, :]

    fn.__name__ = RELATIVE_DISPLACEMENT_NAMES[row]
    fn.__doc__ = f"{RELATIVE_DISPLACEMENT_NAMES[row]} relative displacement (row {row} of D q - y), m."
    return fn


def _static_sag(model: Suspension, index: int):
    def fn(p):
        return [model.static_sag(p)[index]]

    fn.__name__ = DESIGN_GROUPS[index]
    return fn


def suspension_limits(model: Suspension) -> dict:
    """Limits of every constraint group (m), read from the data file (tyre limits derived)."""
    limits = {
        name: float(field(model.data, "limits", name, "value", source="suspension_5dof data")) for name in LIMIT_NAMES
    }
    front_tyre, rear_tyre = model.tyre_deflection_limits()
    return {
        "seat_travel": limits["seat_travel"],
        "front_stroke": limits["suspension_stroke"],
        "rear_stroke": limits["suspension_stroke"],
        "front_tyre": float(front_tyre),
        "rear_tyre": float(rear_tyre),
        "seat_sag": limits["seat_sag"],
        "front_sag": limits["front_sag"],
        "rear_sag": limits["rear_sag"],
    }


def suspension_problem(*, data: dict | None = None, directory=None, **overrides) -> Problem:
    """The suspension design problem of the benchmark, parameters from ``data/suspension_5dof.json``.

    Parameters
    ----------
    data, directory
        Passed to :class:`~dynopt_lite.models.suspension.Suspension` (default: the project's file).
    **overrides
        For widgets and exercises (all SI):

        * road: ``h`` bump height (m), ``v`` speed (m/s), ``Lb`` bump length (m), ``x0`` bump start (m);
        * limits: ``seat_travel``, ``suspension_stroke`` (front and rear), ``seat_sag``, ``front_sag``,
          ``rear_sag`` (m);
        * starting design: ``k1, c1, k2, c2, k3, c3`` (must lie within the bounds);
        * ``horizon`` (s).

    Returns
    -------
    Problem
        With design variables k1..c3, initial state zero, the design constraints ``seat_sag``,
        ``front_sag``, ``rear_sag``, the path constraints ``seat_travel``, ``front_stroke``,
        ``rear_stroke``, ``front_tyre``, ``rear_tyre`` and the cost ``peak_acceleration``.

    Raises
    ------
    ValueError
        For an unknown override (the message lists the allowed names) or a value out of range.
    """
    allowed = ROAD_OVERRIDES + LIMIT_NAMES + DESIGN_VARIABLES + ("horizon",)
    unknown = sorted(set(overrides) - set(allowed))
    if unknown:
        raise ValueError(
            f"suspension_problem: unknown override(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}"
        )
    model = Suspension(data=data, directory=directory)
    road = {k: overrides[k] for k in ROAD_OVERRIDES if k in overrides}
    if road:
        model = model.with_parameters(**road)
    source = "suspension_5dof data"
    limits = suspension_limits(model)
    for name in LIMIT_NAMES:
        if name in overrides:
            value = overrides[name]
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"suspension_problem: limit {name} must be a real number (m); got {value!r}")
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"suspension_problem: limit {name} must be a finite number > 0 (m); got {value!r}")
            if name == "suspension_stroke":
                limits["front_stroke"] = limits["rear_stroke"] = float(value)
            else:
                limits[name] = float(value)

    entries = field(model.data, "design_variables", source=source)
    design = [
        DesignVariable(
            name,
            field(entries, name, "lower", source=source),
            field(entries, name, "upper", source=source),
            overrides.get(name, field(entries, name, "start", source=source)),
        )
        for name in field(entries, "names", source=source)
    ]
    horizon = overrides.get("horizon", field(model.data, "horizon", "T", "value", source=source))
    q0 = field(model.data, "initial_conditions", "q0", "value", source=source)
    qd0 = field(model.data, "initial_conditions", "qd0", "value", source=source)

    path = [
        PathConstraint(name, _relative_displacement(model, row), -limits[name], limits[name])
        for row, name in enumerate(PATH_GROUPS)
    ]
    static = [
        DesignConstraint(name, _static_sag(model, index), -np.inf, limits[name])
        for index, name in enumerate(DESIGN_GROUPS)
    ]
    return Problem(
        model,
        horizon,
        design=design,
        initial_state=(q0, qd0),
        design_constraints=static,
        path_constraints=path,
        cost=Cost(peak=seat_acceleration, peak_name=PEAK_GROUP),
        name="suspension",
    )


def group_limits(problem: Problem) -> dict:
    """Limit (SI) of each path and design constraint group of a suspension problem, by group name."""
    out = {}
    for group in [*problem.path_constraints, *problem.design_constraints]:
        out[group.name] = float(np.max(np.broadcast_to(group.upper, (group.size,))))
    return out


def starting_design(problem: Problem) -> Mapping:
    """The starting design as a name -> value mapping (SI)."""
    return dict(zip(problem.design_names, problem.design_start()))


#: The example's record for the harness, the report and the command line (:mod:`.registry`).
EXAMPLE = Example(
    name="suspension",
    build=suspension_problem,
    problem_name="suspension",
    default_nodes=DEFAULT_NODES,
    description="the 5-DOF vehicle suspension design of the report's Section 8 (min-max seat acceleration)",
    peak_key="peak_seat_acceleration",
    group_limits=group_limits,
    cost_unit="m/s^2",
    table_unit="m/s^2",
    table_note="cost and re-sim peak in m/s^2; design in SI (N/m, N s/m); re-sim: the optimal design "
    "re-simulated with a tight-tolerance integrator",
)

__all__ = [
    "EXAMPLE",
    "DEFAULT_NODES",
    "suspension_problem",
    "seat_acceleration",
    "suspension_limits",
    "group_limits",
    "CONSTRAINT_GROUPS",
    "PATH_GROUPS",
    "DESIGN_GROUPS",
    "PEAK_GROUP",
]
