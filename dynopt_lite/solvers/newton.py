"""Newton's method for the square systems of simulation by optimization
(:func:`dynopt_lite.simulate_formulation`): the defects and boundary conditions of a simultaneous
formulation, with the design and forces held, as n equations in n unknowns.

    g(z) = 0,   z[unknowns] <- z[unknowns] - J^{-1} g(z),   J = dg/dz[:, unknowns] (exact, sparse)

It runs on the unscaled NLP (``scaling=False``: y == z) until the residual relative to the size of
the equations' terms, max_i |g_i| / max(1, (|J| |z|)_i + |g_i|), is at most ``tolerance`` or stops
halving (round-off sets a floor that grows with 1/h^2). Success needs that relative residual at most
max(tolerance, 1e-10), whatever the absolute size of rows with 1/h^2 factors.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..validation import check_finite_scalar, check_int, check_keys
from .base import Built, RawResult, Solver, WarmStart


class Newton(Solver):
    """Newton's method with the exact sparse Jacobian and a sparse direct solve.

    Options: ``tolerance`` (relative residual, default 1e-12), ``max_iterations`` (default 20),
    ``unknowns`` (indices of z solved for; default all).
    """

    name = "newton"
    backend = "scipy"
    kind = "square"
    summary = "Newton's method on the square system of simulation by optimization"
    defaults = {"tolerance": 1e-12, "max_iterations": 20}

    @classmethod
    def check_options(cls, options: dict) -> None:
        check_keys("Newton option", options, ("tolerance", "max_iterations", "unknowns"), "")
        if "tolerance" in options:
            check_finite_scalar("tolerance (Newton's relative residual)", options["tolerance"], positive=True)
        if "max_iterations" in options:
            check_int("max_iterations (Newton iterations)", options["max_iterations"], 1)

    def build(self, nlp) -> NewtonBuilt:
        return NewtonBuilt(self, nlp)


class NewtonBuilt(Built):
    """Newton's method on one square NLP; refuses a system that is not square."""

    def __init__(self, solver: Newton, nlp):
        super().__init__(solver, nlp)
        unknowns = solver.options.get("unknowns")
        self.free = np.arange(nlp.n_z) if unknowns is None else np.asarray(unknowns, dtype=int)
        if nlp.n_g != self.free.size:
            raise ValueError(
                f"simulation mode needs a square system: {nlp.n_g} equations for {self.free.size} "
                f"unknowns (give exactly the initial state as boundary condition)"
            )
        with self.building():
            self.jacobian = nlp.numeric().jacobian_unscaled

    def residual(self, nlp, z):
        """(g, J on the unknowns, relative residual) at z."""
        _, g = nlp.evaluate(z)
        J = sp.csc_matrix(self.jacobian(z)[nlp.n_f :][:, self.free])
        term_size = np.asarray(abs(J) @ np.abs(z[self.free])).ravel() + np.abs(g)
        relative = float(np.max(np.abs(g) / np.maximum(term_size, 1.0), initial=0.0))
        return g, J, relative

    def run(self, y0, warm: WarmStart | None = None, nlp=None) -> RawResult:
        return self.timed(lambda: self._run(nlp or self.nlp, np.array(y0, dtype=float)))

    def _run(self, nlp, z) -> RawResult:
        tolerance = self.solver.options["tolerance"]
        max_iterations = self.solver.options["max_iterations"]
        steps, previous = 0, np.inf
        g, J, relative = self.residual(nlp, z)
        while steps < max_iterations and relative > tolerance and relative < previous / 2:
            previous = relative
            z[self.free] -= spla.spsolve(J, g)
            steps += 1
            g, J, relative = self.residual(nlp, z)
        residual_norm = float(np.max(np.abs(g), initial=0.0))
        success = relative <= max(tolerance, 1e-10)
        return RawResult(
            z,
            success,
            "converged" if success else "newton_not_converged",
            f"Newton: residual {residual_norm:.3g} (relative {relative:.3g}) after {steps} iterations",
            steps,
        )
