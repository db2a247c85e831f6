"""The model interface: equations of motion written once, as a residual.

A model is the "existing simulation software" of Wang & Arora's report (Section 2.1, Eq. 2.1.2):

    R(t, q, qd, qdd, u; p) = M(q, p) qdd + h(t, q, qd, p) - B u = 0

with n generalized coordinates q, nu discretized forces u and named parameters p (masses,
stiffnesses, ...; any of them may be chosen as design variables by a Problem). Every formulation and
both backends evaluate this one residual; nothing else about the dynamics is written anywhere.

A model may also declare nx first-order states x (an actuator torque, a muscle activation) with

    x' = g(t, q, qd, x, u; p)                                       (:meth:`Model.state_derivative`)

beside or instead of its coordinates (n = 0 is allowed). Its residual then takes x as a seventh
argument, R(t, q, qd, qdd, u, p, x); callers go through :meth:`Model.equations` and
:meth:`Model.solve_accelerations`, which pass x exactly when the model has first-order states, so models
without them keep their six-argument residual.

The residual is evaluated on trajectory blocks of shape (n, K) (one column per time point) through the
array namespace :mod:`dynopt_lite.xp`, so the same code runs on NumPy arrays (complex input included)
and on CasADi symbols.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import xp
from ..validation import check_finite_scalar


class Model:
    """Base class of all models.

    Subclasses set :attr:`name`, :attr:`coordinate_names`, :attr:`force_names` and
    :attr:`parameters` (name to SI value) and implement :meth:`residual`; a model with first-order
    states also sets :attr:`state_names` (and :attr:`state_units`), implements
    :meth:`state_derivative` and takes x as the seventh argument of :meth:`residual` (and of
    :meth:`forward_dynamics`, if it overrides it).
    """

    name: str = "model"
    coordinate_names: tuple[str, ...] = ()
    coordinate_units: tuple[str, ...] = ()
    force_names: tuple[str, ...] = ()
    parameters: dict[str, float] = {}
    parameter_units: dict[str, str] = {}
    #: names of the first-order states x (none: a purely second-order model)
    state_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Number of generalized coordinates (degrees of freedom)."""
        return len(self.coordinate_names)

    @property
    def nx(self) -> int:
        """Number of first-order states x."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Number of discretized forces."""
        return len(self.force_names)

    def with_parameters(self, **values) -> Model:
        """A copy of the model with some parameter values replaced (names checked, values finite)."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.parameters = dict(self.parameters)
        for key, value in values.items():
            if key not in self.parameters:
                raise ValueError(
                    f"unknown parameter {key!r} of model {self.name!r}; allowed: {', '.join(self.parameters)}"
                )
            new.parameters[key] = check_finite_scalar(f"parameter {key}", value)
        new.validate()
        return new

    def validate(self) -> None:
        """Check parameter values and state names; subclasses extend (e.g. positive masses)."""
        for key, value in self.parameters.items():
            check_finite_scalar(f"parameter {key} of model {self.name}", value)
        names = tuple(self.state_names)
        if any(not isinstance(name, str) for name in names) or len(set(names)) != len(names):
            raise ValueError(f"state_names of model {self.name!r} must be unique strings; got {names!r}")
        if self.n + self.nx == 0:
            raise ValueError(f"model {self.name!r} has neither coordinates nor first-order states")

    # -- the one equation -------------------------------------------------------------------
    def residual(self, t, q, qd, qdd, u, p: Mapping):
        """Residual of the equations of motion, block (n, K).

        Parameters
        ----------
        t : ndarray, shape (K,)
            Times in s: numeric, except with a free horizon, where they are the symbols T s (write
            time-dependent terms with :mod:`dynopt_lite.xp`).
        q, qd, qdd : block, shape (n, K)
            Generalized coordinates, velocities and accelerations (SI).
        u : block, shape (nu, K), or None when the model has no forces
        p : mapping
            Parameter name to value (numeric or symbolic scalar).
        """
        raise NotImplementedError

    def state_derivative(self, t, q, qd, x, u, p: Mapping):
        """g(t, q, qd, x, u; p), block (nx, K): the rates of the first-order states (models with
        ``state_names`` implement it; x is a block (nx, K), the other arguments as in :meth:`residual`)."""
        raise NotImplementedError(f"model {self.name!r} declares no first-order states")

    # -- what formulations call: x passed exactly when the model has first-order states ------
    def equations(self, t, q, qd, qdd, u, p: Mapping, x=None):
        """The residual R, block (n, K), with the first-order states ``x`` when the model has them."""
        if self.nx:
            return self.residual(t, q, qd, qdd, u, p, x)
        return self.residual(t, q, qd, qdd, u, p)

    def solve_accelerations(self, t, q, qd, u, p: Mapping, x=None):
        """The forward dynamics qdd, block (n, K), with the first-order states ``x`` when the model
        has them."""
        if self.nx:
            return self.forward_dynamics(t, q, qd, u, p, x)
        return self.forward_dynamics(t, q, qd, u, p)

    # -- derived from the residual -----------------------------------------------------------
    def forward_dynamics(self, t, q, qd, u, p: Mapping, *x):
        """Accelerations qdd = M^-1 (B u - h), block (n, K), derived from the residual alone
        (``x``: the first-order states, for a model that has them).

        The residual is linear in qdd, so column i of M is R(qdd = e_i) - R(qdd = 0) exactly.
        Models with a cheaper route may override this.
        """
        n = self.n
        K = q.shape[1]
        zero = xp.zeros(n, K, like=q)
        if n == 0:
            return zero
        r0 = self.residual(t, q, qd, zero, u, p, *x)
        columns = []
        for i in range(n):
            e_i = _unit_block(n, K, i, like=q)
            columns.append(self.residual(t, q, qd, e_i, u, p, *x) - r0)
        entries = [[columns[j][i, :] for j in range(n)] for i in range(n)]
        return xp.solve_points(entries, -r0)

    def parameter_map(self, overrides: Mapping | None = None) -> dict:
        """Parameter values with ``overrides`` (e.g. design variables) applied."""
        values = dict(self.parameters)
        if overrides:
            values.update(overrides)
        return values


def _unit_block(n: int, K: int, i: int, like):
    block = np.zeros((n, K))
    block[i, :] = 1.0
    return xp.constant(block, like)
