"""First-order actuator dynamics on any model: the forces follow their excitations with a lag.

    R_base(t, q, qd, qdd, x; p) = 0          the model's own equations, driven by the actuator forces x
    x' = (e - x) / tau_a                     (:meth:`ForceActivation.state_derivative`)

The actuator forces x (N or N m, one per force of the base model) are the first-order states; the
excitations e (same units: the force the actuator is commanded to) are the new forces u of the
problem. With the time constant tau_a (s, the model parameter ``activation_time_constant``, so it may
be a design variable) a force cannot jump: it relaxes toward its excitation, the torque-actuator
analogue of muscle activation dynamics in Moco and bioptim. As tau_a -> 0 the base model returns.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..validation import check_finite_scalar
from .base import Model

#: name of the time-constant parameter, s
TIME_CONSTANT = "activation_time_constant"


class ForceActivation(Model):
    """The base model with first-order activation dynamics of its forces.

    Parameters
    ----------
    model : Model
        A model with forces (nu >= 1) and no first-order states of its own.
    time_constant : float
        tau_a, s (> 0).

    Attributes
    ----------
    base : Model
        The wrapped model; its attributes (joint ranges, torque limits, segment data) are readable on
        this one too.
    """

    def __init__(self, model: Model, time_constant: float = 0.04):
        if not isinstance(model, Model):
            raise TypeError(f"model must be a dynopt_lite Model; got {type(model).__name__}")
        if not model.nu or model.nx:
            raise ValueError(
                f"ForceActivation needs a model with forces and no first-order states; model {model.name!r} has "
                f"{model.nu} forces and {model.nx} first-order states"
            )
        self.base = model
        self.name = f"{model.name}_activation"
        self.coordinate_names = tuple(model.coordinate_names)
        self.coordinate_units = tuple(model.coordinate_units)
        self.state_names = tuple(model.force_names)
        self.force_names = tuple(f"{name}_excitation" for name in model.force_names)
        self.parameters = {**model.parameters, TIME_CONSTANT: time_constant}
        self.parameter_units = {**model.parameter_units, TIME_CONSTANT: "s"}
        self.validate()

    def __getattr__(self, name):
        if name == "base":  # not yet set (a copy under construction)
            raise AttributeError(name)
        return getattr(self.base, name)

    def validate(self) -> None:
        super().validate()
        check_finite_scalar(f"parameter {TIME_CONSTANT} (s)", self.parameters[TIME_CONSTANT], positive=True)

    def residual(self, t, q, qd, qdd, u, p: Mapping, x=None):
        """The base model's residual with the actuator forces x as its forces."""
        return self.base.residual(t, q, qd, qdd, x, p)

    def forward_dynamics(self, t, q, qd, u, p: Mapping, x=None):
        """The base model's forward dynamics (its own, cheaper route if it has one) under the forces x."""
        return self.base.forward_dynamics(t, q, qd, x, p)

    def state_derivative(self, t, q, qd, x, u, p: Mapping):
        """x' = (e - x) / tau_a."""
        return (u - x) / p[TIME_CONSTANT]
