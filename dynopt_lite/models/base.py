"""The model interface: equations of motion written once, as a residual.

A model is the "existing simulation software" of Wang & Arora's report (Section 2.1, Eq. 2.1.2):

    R(t, q, qd, qdd, u; p) = M(q, p) qdd + h(t, q, qd, p) - B u = 0

with n generalized coordinates q, nu discretized forces u and named parameters p (masses,
stiffnesses, ...; any of them may be chosen as design variables by a Problem). Every formulation and
both backends evaluate this one residual; nothing else about the dynamics is written anywhere.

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
    :attr:`parameters` (name to SI value) and implement :meth:`residual`.
    """

    name: str = "model"
    coordinate_names: tuple[str, ...] = ()
    coordinate_units: tuple[str, ...] = ()
    force_names: tuple[str, ...] = ()
    parameters: dict[str, float] = {}
    parameter_units: dict[str, str] = {}

    @property
    def n(self) -> int:
        """Number of generalized coordinates (degrees of freedom)."""
        return len(self.coordinate_names)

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
        """Check parameter values; subclasses extend (e.g. positive masses)."""
        for key, value in self.parameters.items():
            check_finite_scalar(f"parameter {key} of model {self.name}", value)

    # -- the one equation -------------------------------------------------------------------
    def residual(self, t, q, qd, qdd, u, p: Mapping):
        """Residual of the equations of motion, block (n, K).

        Parameters
        ----------
        t : ndarray, shape (K,)
            Times in s (always numeric).
        q, qd, qdd : block, shape (n, K)
            Generalized coordinates, velocities and accelerations (SI).
        u : block, shape (nu, K), or None when the model has no forces
        p : mapping
            Parameter name to value (numeric or symbolic scalar).
        """
        raise NotImplementedError

    # -- derived from the residual -----------------------------------------------------------
    def forward_dynamics(self, t, q, qd, u, p: Mapping):
        """Accelerations qdd = M^-1 (B u - h), block (n, K), derived from the residual alone.

        The residual is linear in qdd, so column i of M is R(qdd = e_i) - R(qdd = 0) exactly.
        Models with a cheaper route may override this.
        """
        n = self.n
        K = q.shape[1]
        zero = xp.zeros(n, K, like=q)
        r0 = self.residual(t, q, qd, zero, u, p)
        columns = []
        for i in range(n):
            e_i = _unit_block(n, K, i, like=q)
            columns.append(self.residual(t, q, qd, e_i, u, p) - r0)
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
