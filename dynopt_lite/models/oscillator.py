"""Single-DOF damped oscillator under harmonic forcing, with its closed-form response.

    m qdd + c qd + k q = F0 sin(omega t) + u(t)

q in m, forces in N. The optional control force u (``actuated=True``) lets the oscillator also
serve as a small optimal-control test. The closed form is the verification anchor of every
formulation (observed orders of accuracy).
"""

from __future__ import annotations

import numpy as np

from .. import xp
from ..validation import check_finite_scalar
from .base import Model


class Oscillator(Model):
    """Damped harmonic oscillator.

    Parameters
    ----------
    mass : float, kg
    damping : float, N s/m
    stiffness : float, N/m
    force_amplitude : float, N
    force_frequency : float, rad/s
    actuated : bool
        Add a control force u (one force, N) to the right-hand side.
    """

    name = "oscillator"
    coordinate_names = ("q",)
    coordinate_units = ("m",)
    parameter_units = {"m": "kg", "c": "N s/m", "k": "N/m", "F0": "N", "omega": "rad/s"}

    def __init__(
        self,
        mass: float = 1.0,
        damping: float = 0.4,
        stiffness: float = 4.0,
        force_amplitude: float = 1.0,
        force_frequency: float = 3.0,
        actuated: bool = False,
    ):
        if not isinstance(actuated, (bool, np.bool_)):
            raise TypeError(
                f"actuated must be a bool (True adds a control force u); got {type(actuated).__name__} {actuated!r}"
            )
        self.parameters = {"m": mass, "c": damping, "k": stiffness, "F0": force_amplitude, "omega": force_frequency}
        self.force_names = ("u",) if actuated else ()
        self.validate()

    def validate(self) -> None:
        super().validate()
        check_finite_scalar("parameter m (mass) of the oscillator", self.parameters["m"], positive=True)
        check_finite_scalar("parameter k (stiffness) of the oscillator", self.parameters["k"], nonnegative=True)
        check_finite_scalar("parameter c (damping) of the oscillator", self.parameters["c"], nonnegative=True)

    def residual(self, t, q, qd, qdd, u, p):
        forcing = p["F0"] * xp.sin(p["omega"] * xp.constant(t, q))
        r = p["m"] * qdd[0, :] + p["c"] * qd[0, :] + p["k"] * q[0, :] - forcing
        if self.nu:
            r = r - u[0, :]
        return xp.stack([r], like=q)


def oscillator_exact(t, q0: float, v0: float, m: float, c: float, k: float, F0: float, omega: float, **other):
    """Closed-form response (q, qd, qdd) of the unactuated oscillator, each of shape t.shape.

    The parameters may come as a problem's parameter mapping (``**problem.parameters(design)``): its
    other entries (``horizon``, T) do not enter the response and are ignored (``other``).

    Steady state Im(F0 e^{i omega t} / (k - m omega^2 + i c omega)) plus the homogeneous solution
    A e^{l1 t} + B e^{l2 t} fitted to q(0) = q0, qd(0) = v0 (l1 != l2 required: not critically damped).
    """
    t = np.asarray(t, dtype=float)
    Z = F0 / (k - m * omega**2 + 1j * c * omega)
    disc = np.sqrt(complex(c**2 - 4 * m * k))
    if abs(disc) < 1e-12 * max(c, 1.0):
        raise ValueError("oscillator_exact: critically damped case (c^2 = 4 m k) is not supported")
    l1, l2 = (-c + disc) / (2 * m), (-c - disc) / (2 * m)
    # homogeneous part matches the initial values minus the particular solution's
    qp0, vp0 = Z.imag, (1j * omega * Z).imag
    A = ((v0 - vp0) - l2 * (q0 - qp0)) / (l1 - l2)
    B = (q0 - qp0) - A
    e1, e2, ew = np.exp(l1 * t), np.exp(l2 * t), np.exp(1j * omega * t)
    q = (A * e1 + B * e2).real + (Z * ew).imag
    qd = (A * l1 * e1 + B * l2 * e2).real + (1j * omega * Z * ew).imag
    qdd = (A * l1**2 * e1 + B * l2**2 * e2).real + (-(omega**2) * Z * ew).imag
    return q, qd, qdd
