"""5-DOF vehicle suspension (half car with a driver seat) driving over one road bump.

The benchmark of the report's Section 8 example (``docs/suspension_5dof.md``) with
a *documented substitute* parameter set read from ``data/suspension_5dof.json`` (the literature values
of Haug & Arora 1979 could not be obtained; every value there carries its unit and provenance).

Coordinates (about static equilibrium, small pitch angle, so gravity drops out of the dynamics)::

    q = [z1, z2, theta, z4, z5]    (m, m, rad, m, m)

z1 driver + seat vertical, z2 body heave at its mass centre, theta body pitch (+ = nose up), z4 front
wheel vertical, z5 rear wheel vertical. Five spring-damper elements stretch by the relative
displacements (all in m)::

    delta1 = z1 - (z2 + d theta)        seat travel            (k1, c1)
    delta2 = (z2 + a theta) - z4        front suspension stroke (k2, c2)
    delta3 = (z2 - b theta) - z5        rear suspension stroke  (k3, c3)
    delta4 = z4 - y_f(t)                front tyre deflection   (k4, c4)
    delta5 = z5 - y_r(t)                rear tyre deflection    (k5, c5)

that is ``delta = D q - y(t)`` with a constant 5 x 5 matrix D and ``y = (0, 0, 0, y_f, y_r)``. The
potential energy ``V = 1/2 sum_i k_i delta_i^2`` (J) and the dissipation ``1/2 sum_i c_i (d delta_i/dt)^2``
give the equations of motion, written once as the residual (N, N m)::

    R = M qdd + D^T diag(c) (D qd - yd) + D^T diag(k) (D q - y)
      = M qdd + C qd + K q - F(t),      M = diag(m1, m2, I, m4, m5),
      C = D^T diag(c) D,  K = D^T diag(k) D,  F = (0, 0, 0, k4 y_f + c4 dy_f, k5 y_r + c5 dy_r).

Road: one (1 - cos) bump of height h and length Lb starting x0 ahead of the front wheel at t = 0::

    y(x) = h/2 (1 - cos(2 pi (x - x0)/Lb))  for x0 <= x <= x0 + Lb, else 0     (m)
    y_f(t) = y(v t),   y_r(t) = y(v t - L),   L = a + b                       (the rear wheel is L/v later)

Static quantities (design constraints): loads on the suspensions (N)::

    W_f = g (m2 b + m1 (b + d)) / L,   W_r = g (m2 a + m1 (a - d)) / L

static sags m1 g / k1, W_f / k2, W_r / k3 (m) and tyre deflection limits (W_f + m4 g) / k4,
(W_r + m5 g) / k5 (m).

Every equation is written with :mod:`dynopt_lite.xp`, so it runs on NumPy arrays (complex input
included) and on CasADi symbols; any parameter may be a symbolic scalar.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import numpy as np

from .. import xp
from ..datafiles import field, load_data
from ..validation import MissingFieldError, check_finite_scalar
from .base import Model

DESIGN_VARIABLES = ("k1", "c1", "k2", "c2", "k3", "c3")
RELATIVE_DISPLACEMENT_NAMES = ("seat_travel", "front_stroke", "rear_stroke", "front_tyre", "rear_tyre")
ROAD_PARAMETERS = ("v", "h", "Lb", "x0")

_MASSES = ("m1", "m2", "I", "m4", "m5")
_SPRINGS = ("k1", "k2", "k3", "k4", "k5")
_DAMPERS = ("c1", "c2", "c3", "c4", "c5")
# (parameter, meaning, check): "positive" means > 0, "nonnegative" >= 0
_CHECKS = (
    [(m, "mass or inertia", "positive") for m in _MASSES]
    + [
        ("a", "length", "positive"),
        ("b", "length", "positive"),
        ("Lb", "bump length", "positive"),
        ("k4", "tyre stiffness", "positive"),
        ("k5", "tyre stiffness", "positive"),
        ("k1", "spring stiffness", "positive"),
        ("k2", "spring stiffness", "positive"),
        ("k3", "spring stiffness", "positive"),
        ("g", "gravity", "positive"),
        ("v", "speed", "positive"),
        ("x0", "bump start; q(0) = 0 is static equilibrium only on flat road", "nonnegative"),
    ]
    + [(c, "damping", "nonnegative") for c in _DAMPERS]
)
_REQUIRED = _MASSES + _SPRINGS + _DAMPERS + ("a", "b", "d", "g") + ROAD_PARAMETERS + DESIGN_VARIABLES


class Suspension(Model):
    """The 5-DOF suspension benchmark model.

    Parameters
    ----------
    data : dict, optional
        The benchmark definition (the content of ``suspension_5dof.json``); read with
        ``load_data("suspension_5dof", directory)`` when omitted.
    directory : str or Path, optional
        Folder holding ``suspension_5dof.json`` (default: the project's ``data/``).

    Attributes
    ----------
    parameters : dict
        Model parameters (``data["parameters"]``), road parameters v, h, Lb, x0 and the design
        variables k1, c1, k2, c2, k3, c3 at their starting design, all SI.
    data : dict
        The whole benchmark definition (horizon, initial conditions, bounds, limits, groups).
    """

    name = "suspension_5dof"
    coordinate_names = ("z1", "z2", "theta", "z4", "z5")
    coordinate_units = ("m", "m", "rad", "m", "m")
    force_names = ()

    def __init__(self, data: dict | None = None, directory: str | Path | None = None):
        self.data = load_data("suspension_5dof", directory) if data is None else data
        source = "suspension_5dof data"
        parameters, units = {}, {}
        for name, entry in field(self.data, "parameters", source=source).items():
            parameters[name] = field(entry, "value", source=f"{source}, parameter {name}")
            units[name] = field(entry, "unit", source=f"{source}, parameter {name}")
        for name in ROAD_PARAMETERS:
            parameters[name] = field(self.data, "road", name, "value", source=source)
            units[name] = field(self.data, "road", name, "unit", source=source)
        for name in field(self.data, "design_variables", "names", source=source):
            parameters[name] = field(self.data, "design_variables", name, "start", source=source)
            units[name] = field(self.data, "design_variables", name, "unit", source=source)
        missing = sorted(set(_REQUIRED) - set(parameters))
        if missing:
            raise MissingFieldError(f"{source}: missing parameter(s) {', '.join(missing)}")
        self.parameters = parameters
        self.parameter_units = units
        self.validate()

    def validate(self) -> None:
        """Reject non-finite values, non-positive masses, lengths, stiffnesses, g, v and negative damping.

        Raises
        ------
        ValueError
            Naming the offending parameter and the allowed range.
        """
        super().validate()
        for key, meaning, rule in _CHECKS:
            check_finite_scalar(
                f"parameter {key} ({meaning}) of model {self.name}",
                self.parameters[key],
                positive=rule == "positive",
                nonnegative=rule == "nonnegative",
            )

    # -- kinematics of the elements ---------------------------------------------------------
    def displacement_coefficients(self, p: Mapping | None = None) -> list[list]:
        """Entries of the constant matrix D of ``delta = D q - y(t)`` as nested lists.

        Structural zeros are the Python int 0; other entries are ints or (possibly symbolic) values
        of a, b, d, so the lists serve the NumPy and the CasADi path alike.
        """
        p = self.parameter_map(p)
        a, b, d = p["a"], p["b"], p["d"]
        return [[1, -1, -d, 0, 0], [0, 1, a, -1, 0], [0, 1, -b, 0, -1], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]]

    def relative_displacement_matrix(self, p: Mapping | None = None) -> np.ndarray:
        """D as a NumPy 5 x 5 array (numeric p; entries dimensionless or in m/rad)."""
        return np.array(self.displacement_coefficients(p))

    def relative_displacements(self, t, q, p: Mapping | None = None):
        """Relative displacements ``D q - y(t)``, block (5, K), in m.

        Rows: seat travel, front stroke, rear stroke, front tyre, rear tyre deflection
        (:data:`RELATIVE_DISPLACEMENT_NAMES`). ``q`` may be a NumPy (complex) or CasADi block.
        """
        p = self.parameter_map(p)
        like = _symbolic_like(q, *p.values())
        y_f, y_r, _, _ = self._road_rows(t, p, like)
        delta = _apply(self.displacement_coefficients(p), _rows(q))
        return xp.stack(_minus_road(delta, y_f, y_r), like=like)

    # -- the one equation -------------------------------------------------------------------
    def residual(self, t, q, qd, qdd, u, p: Mapping):
        """``M qdd + D^T diag(c) (D qd - yd) + D^T diag(k) (D q - y)``, block (5, K), N and N m.

        Parameters
        ----------
        t : ndarray, shape (K,)
            Times in s.
        q, qd, qdd : block, shape (5, K)
            Coordinates (m, rad), velocities and accelerations.
        u : None
            The model has no discretized forces.
        p : mapping
            Parameter values (numeric, complex or symbolic scalars).
        """
        like = _symbolic_like(q, qd, qdd, *p.values())
        q, qd, qdd = (_as_like(block, like) for block in (q, qd, qdd))
        D = self.displacement_coefficients(p)
        y_f, y_r, dy_f, dy_r = self._road_rows(t, p, like)
        delta = _minus_road(_apply(D, _rows(q)), y_f, y_r)
        delta_rate = _minus_road(_apply(D, _rows(qd)), dy_f, dy_r)
        element_forces = [p[k] * s + p[c] * r for k, c, s, r in zip(_SPRINGS, _DAMPERS, delta, delta_rate)]
        generalized = _apply(_transpose(D), element_forces)
        rows = [p[m] * qdd[j, :] + generalized[j] for j, m in enumerate(_MASSES)]
        return xp.stack(rows, like=like)

    def forward_dynamics(self, t, q, qd, u, p: Mapping):
        """Accelerations ``qdd = M^-1 (F - C qd - K q)``, block (5, K); M is diagonal."""
        K = np.shape(t)[0]
        like = _symbolic_like(q, qd, *p.values())
        r0 = self.residual(t, q, qd, xp.zeros(self.n, K, like=like if like is not None else q), u, p)
        return xp.stack([-r0[j, :] / p[m] for j, m in enumerate(_MASSES)], like=like)

    # -- numeric matrices and energies ------------------------------------------------------
    def mass_matrix(self, p: Mapping | None = None) -> np.ndarray:
        """M = diag(m1, m2, I, m4, m5) in kg and kg m^2 (numeric p)."""
        p = self.parameter_map(p)
        return np.diag([p[m] for m in _MASSES])

    def stiffness_matrix(self, p: Mapping | None = None) -> np.ndarray:
        """K = D^T diag(k1..k5) D, symmetric 5 x 5 (N/m, N, N m/rad; numeric p)."""
        p = self.parameter_map(p)
        D = self.relative_displacement_matrix(p)
        return D.T @ np.diag([p[k] for k in _SPRINGS]) @ D

    def damping_matrix(self, p: Mapping | None = None) -> np.ndarray:
        """C = D^T diag(c1..c5) D, symmetric 5 x 5 (N s/m, N s, N m s/rad; numeric p)."""
        p = self.parameter_map(p)
        D = self.relative_displacement_matrix(p)
        return D.T @ np.diag([p[c] for c in _DAMPERS]) @ D

    def potential_energy(self, t, q, p: Mapping | None = None):
        """``V = 1/2 sum_i k_i delta_i^2`` in J, one value per column of q (a row of length K)."""
        p = self.parameter_map(p)
        delta = self.relative_displacements(t, q, p)
        terms = [0.5 * p[k] * delta[i, :] * delta[i, :] for i, k in enumerate(_SPRINGS)]
        total = terms[0]
        for term in terms[1:]:
            total = total + term
        return total

    # -- road -------------------------------------------------------------------------------
    def road_profile(self, x, p: Mapping | None = None):
        """Road height y(x) in m at distances x (m) travelled by the front wheel (NumPy)."""
        p = self.parameter_map(p)
        return _bump(np.asarray(x, dtype=float), p["h"], p["x0"], p["Lb"])[0]

    def road_inputs(self, t, p: Mapping | None = None):
        """Road under the wheels at times t (s): ``(y_f, y_r, dy_f, dy_r)`` in m and m/s.

        NumPy arrays of shape ``t.shape`` for numeric p (CasADi rows if p is symbolic).
        """
        return self._road_rows(np.asarray(t, dtype=float), self.parameter_map(p), None)

    def _road_rows(self, t, p, like):
        """Road inputs as rows combinable with ``like`` (a CasADi symbol, or None for NumPy)."""
        road = [p[k] for k in ("v", "h", "Lb", "x0", "a", "b")]
        v, h, Lb, x0, a, b = road
        if xp.is_symbolic(*road):
            t = xp.constant(np.asarray(t, dtype=float), _symbolic_like(*road))
        y_f, slope_f = _bump(v * t, h, x0, Lb)
        y_r, slope_r = _bump(v * t - (a + b), h, x0, Lb)
        rows = (y_f, y_r, v * slope_f, v * slope_r)
        if like is None or xp.is_symbolic(*road):
            return rows
        return tuple(xp.constant(r, like) for r in rows)

    # -- static quantities ------------------------------------------------------------------
    def static_loads(self, p: Mapping | None = None):
        """Static loads ``(W_f, W_r)`` in N on the front and rear suspension (seat included)."""
        p = self.parameter_map(p)
        g, m1, m2, a, b, d = (p[k] for k in ("g", "m1", "m2", "a", "b", "d"))
        wheelbase = a + b
        return (g * (m2 * b + m1 * (b + d)) / wheelbase, g * (m2 * a + m1 * (a - d)) / wheelbase)

    def tyre_deflection_limits(self, p: Mapping | None = None):
        """Static tyre deflections ``((W_f + m4 g)/k4, (W_r + m5 g)/k5)`` in m: the dynamic limits."""
        p = self.parameter_map(p)
        W_f, W_r = self.static_loads(p)
        return (W_f + p["m4"] * p["g"]) / p["k4"], (W_r + p["m5"] * p["g"]) / p["k5"]

    def static_sag(self, p: Mapping | None = None):
        """Static sags ``(m1 g / k1, W_f / k2, W_r / k3)`` in m (seat, front, rear); p may be symbolic."""
        p = self.parameter_map(p)
        W_f, W_r = self.static_loads(p)
        return p["m1"] * p["g"] / p["k1"], W_f / p["k2"], W_r / p["k3"]


# -- helpers --------------------------------------------------------------------------------
def _bump(x, h, x0, Lb):
    """(1 - cos) bump: height y(x) in m and slope dy/dx, for NumPy (complex) or CasADi x."""
    s = (x - x0) / Lb
    if isinstance(s, (ca.SX, ca.MX, ca.DM)):
        inside = (s >= 0) * (s <= 1)  # 0/1 expression, zero derivative
    else:
        inside = ((np.real(s) >= 0) & (np.real(s) <= 1)).astype(float)
    phase = 2 * math.pi * s
    return inside * (0.5 * h) * (1 - xp.cos(phase)), inside * (math.pi * h / Lb) * xp.sin(phase)


def _rows(block):
    return [block[j, :] for j in range(block.shape[0])]


def _is_zero(coefficient) -> bool:
    return isinstance(coefficient, int) and coefficient == 0


def _apply(matrix, rows):
    """Rows of ``matrix @ block`` for a nested-list matrix, skipping structural zeros."""
    result = []
    for coefficients in matrix:
        terms = [c * r for c, r in zip(coefficients, rows) if not _is_zero(c)]
        total = terms[0]
        for term in terms[1:]:
            total = total + term
        result.append(total)
    return result


def _transpose(matrix):
    return [list(column) for column in zip(*matrix)]


def _minus_road(rows, front, rear):
    """Subtract y = (0, 0, 0, front, rear) from five rows."""
    return rows[:3] + [rows[3] - front, rows[4] - rear]


def _symbolic_like(*values):
    """The first CasADi symbol among ``values``, or None."""
    return next((v for v in values if xp.is_symbolic(v)), None)


def _as_like(block, like):
    if like is None or xp.is_symbolic(block):
        return block
    return xp.constant(np.asarray(block, dtype=float), like)
