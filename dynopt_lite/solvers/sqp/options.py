"""The options of the library's SQP: one frozen record, checked when the solver is built.

:func:`check_options` turns the keyword options of ``dl.solve(..., solver="sqp", **options)`` into a
:class:`SQPOptions`; a bad option gets a ValueError or TypeError that names it and the allowed values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

#: QP solvers of ``casadi.conic`` that the SQP accepts (sparse convex QP; "highs" only when asked for by
#: name: it can kill the process, see :class:`SQPOptions`)
QP_SOLVERS = ("piqp", "osqp", "qrqp", "proxqp", "qpoases", "daqp", "ipqp", "highs")
#: QP solver options by plugin (merged under the caller's ``qpsol_options``)
QP_DEFAULTS = {
    "piqp": {"piqp": {"eps_abs": 1e-8, "eps_rel": 1e-9, "max_iter": 200}},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000, "polish": True}},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "proxqp": {},
    "qpoases": {"sparse": True, "printLevel": "none"},
}
SWITCHES = ("second_order_correction", "working_set_step", "verbose")
POSITIVE = ("max_wall_time", "tol", "constr_viol_tol", "delta_min", "delta_max")


@dataclass(frozen=True)
class SQPOptions:
    """The SQP's options (the keys of :data:`DEFAULTS`), validated on construction."""

    max_iter: int = 200  # SQP iterations
    max_wall_time: float = np.inf  # s, wall time of the solve
    tol: float = 1e-6  # dual infeasibility, relative to max(1, mean |lam| / 100) as in IPOPT
    constr_viol_tol: float = 1e-8  # primal infeasibility, in scaled units
    qpsol: str = "piqp"  # a convex QP solver of casadi.conic (not "highs": it can kill the process)
    qpsol_options: dict = field(default_factory=dict)  # passed to casadi.conic
    delta_min: float = 1e-8  # smallest nonzero Hessian regularization
    proximal: float = 1.0  # first weight of the proximal term delta I (0: none), adapted to the step lengths
    delta_max: float = 1e8  # largest; beyond it the solve stops with "regularization_failed"
    second_order_correction: bool = True
    working_set_step: bool = True  # try the last QP's working set by one KKT solve before the QP solver
    verbose: bool = False  # print one line per iteration

    def __post_init__(self):
        if not isinstance(self.qpsol, str) or self.qpsol not in QP_SOLVERS or not ca.has_conic(self.qpsol):
            available = ", ".join(repr(name) for name in QP_SOLVERS if ca.has_conic(name))
            raise ValueError(
                f"sqp option qpsol must be one of {available} (the convex QP solvers of casadi.conic installed "
                f"here); got {self.qpsol!r}"
            )
        if not isinstance(self.qpsol_options, dict):
            raise TypeError("sqp option qpsol_options must be a dict")
        for name in SWITCHES:
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"sqp option {name} must be True or False; got {value!r}")
        if not isinstance(self.max_iter, (int, np.integer)) or self.max_iter < 0:
            raise ValueError(f"sqp option max_iter must be a non-negative integer; got {self.max_iter!r}")
        if not isinstance(self.proximal, (int, float, np.floating)) or not self.proximal >= 0:
            raise ValueError(f"sqp option proximal must be a non-negative number; got {self.proximal!r}")
        for name in POSITIVE:
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating)) or not value > 0:
                raise ValueError(f"sqp option {name} must be a positive number; got {value!r}")

    def qp_options(self) -> dict:
        """The options of ``casadi.conic`` for the QP solver: :data:`QP_DEFAULTS` of the plugin under the
        caller's ``qpsol_options``, and no exception on a failed QP (the SQP handles it)."""
        return {"error_on_fail": False, **QP_DEFAULTS.get(self.qpsol, {}), **self.qpsol_options}


#: options of the SQP and their defaults
DEFAULTS = {
    f.name: f.default_factory() if f.default is dataclasses.MISSING else f.default
    for f in dataclasses.fields(SQPOptions)
}


def check_options(options: dict) -> SQPOptions:
    """``options`` over :data:`DEFAULTS` as an :class:`SQPOptions`; a ValueError names an unknown option
    and the allowed ones."""
    unknown = sorted(set(options) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown option {unknown[0]!r} of solver 'sqp'; allowed: {', '.join(DEFAULTS)}")
    return SQPOptions(**options)
