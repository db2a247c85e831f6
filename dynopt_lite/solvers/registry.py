"""The one registry of solvers: name -> solver class (:class:`~dynopt_lite.solvers.base.Solver`),
read by :func:`dynopt_lite.solve`, the session, the command line, the widgets and the lessons.

Everything that needs to know something about a solver asks its class here (its backend, kind,
option defaults, warm-start options); nothing else compares solver names.
"""

from __future__ import annotations

from .base import Solver
from .casadi_backend import IPOPT, SQPMethod
from .library_sqp import LibrarySQP
from .newton import Newton
from .scipy_backend import SLSQP, TrustConstr

#: every solver, in the order of the tables: the optimizers of each backend, then the square-system one
REGISTRY: dict[str, type[Solver]] = {
    cls.name: cls for cls in (TrustConstr, SLSQP, IPOPT, SQPMethod, LibrarySQP, Newton)
}
#: the optimizers of each backend (``solve(backend=..., solver=...)``), the first one its default
SOLVERS: dict[str, tuple[str, ...]] = {}
for _name, _cls in REGISTRY.items():
    if _cls.kind == "optimizer":
        SOLVERS.setdefault(_cls.backend, ())
        SOLVERS[_cls.backend] += (_name,)
DEFAULT_SOLVER = {backend: names[0] for backend, names in SOLVERS.items()}
#: backend of each optimizer
BACKEND_OF = {name: backend for backend, names in SOLVERS.items() for name in names}
#: the library's option defaults per solver that the answer depends on (each class's ``defaults``),
#: as ``{solver: {option: value}}``: what the harness records in its rows
SOLVER_OPTIONS = {
    name: dict(cls.defaults) for name, cls in REGISTRY.items() if cls.defaults and cls.kind == "optimizer"
}


def solver_class(name: str, backend: str | None = None, kind: str = "optimizer") -> type[Solver]:
    """The class of solver ``name`` of kind ``kind`` ("optimizer" or "square"; of ``backend`` when
    given): a ValueError names the allowed solvers otherwise."""
    from ..validation import check_choice

    allowed = tuple(n for n, cls in REGISTRY.items() if cls.kind == kind)
    if backend is not None:
        check_choice("backend", backend, SOLVERS)
        allowed = tuple(n for n in allowed if REGISTRY[n].backend == backend)
        check_choice(f"solver for backend {backend!r}", name, allowed)
    else:
        check_choice("solver", name, allowed)
    return REGISTRY[name]


def solver_table() -> str:
    """The solvers of each backend, one line each (the default first), for docstrings."""
    lines = []
    for backend, names in SOLVERS.items():
        lines.append(f"{backend}:")
        lines.extend(f"    {name!r:16s} {REGISTRY[name].summary}" for name in names)
    return "\n".join(lines)
