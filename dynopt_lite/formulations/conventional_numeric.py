"""The numeric side of the conventional (nested) formulation: the converged Newmark response at a
decision vector z, the cost and constraints on it, and their gradients by design sensitivity
analysis (Wang & Arora, Section 4.2).

:class:`NestedNumerics` is a mixin of :class:`~dynopt_lite.formulations.conventional.Conventional`.
A mixin, not a helper object owned by the formulation: its methods are the formulation's own public
surface (:class:`~dynopt_lite.formulations.conventional_nlp.ConventionalNLP`, the lessons' helpers of
:mod:`~dynopt_lite.formulations.sensitivity`, the lessons and the tests call ``response``, ``values``,
``evaluated``, ``functions_on``, ``gradients``, ``start``, ``shooting_diagnosis`` and ``counts`` on
the formulation), and they read the formulation's grid, layout and options throughout, so a helper
would need a back reference and a forwarding method for every name. The mixin imports nothing of the
formulation (no import cycle); the formulation calls :meth:`NestedNumerics.init_numerics` in its
constructor. It reads these attributes of the formulation: ``problem``, ``t``, ``h``, ``nodes``,
``n``, ``nb``, ``nu``, ``nz``, ``n_g``, ``n_theta``, ``T``, ``layout``, ``lbz``, ``ubz``, ``W``,
``control_t``, ``functions`` (:class:`~dynopt_lite.formulations.nodal.NodalFunctions`),
``free_initial_state``, ``has_peak``, ``beta``, ``gamma``, ``newton_tol``, ``newton_max_iter``, and
its methods ``initial_state_of``, ``nodal_forces`` and ``evaluate``.

The response. A numeric z gives one Newmark integration
(:func:`~dynopt_lite.formulations.time_stepping.integrate_newmark`) at its control values, initial
state and design, cached on the last few theta (beta does not enter it); the functions' values at z
are cached on the last few z (optimizers ask repeatedly).

The gradients: ``gradient="direct"`` (one recursion per variable of theta) or ``"adjoint"`` (one per
function); ``"auto"`` picks the one with fewer recursions. The control values enter the residual
through R_c = R_u W (:func:`~dynopt_lite.formulations.sensitivity.control_partials`), the initial
state through the start of the recursion (identity sensitivities; its adjoint is the load the
recursion passes back to node 0). The partial derivatives G_w of the functions in the nodal values
(forces included) come from :class:`~dynopt_lite.formulations.nodal.NodalFunctions` (coloured complex
steps).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..derivatives import ComplexStepJacobian
from ..validation import check_choice
from .sensitivity import GRADIENT_METHODS, adjoint_variables, control_partials, direct_sensitivities, residual_partials
from .time_stepping import NewmarkConvergenceError, NewmarkResponse, integrate_newmark


class NestedNumerics:
    """The numeric Newmark response of the conventional formulation and its design sensitivity
    gradients (see the module docstring)."""

    def init_numerics(self) -> None:
        """The empty caches and the counts of simulations and gradient evaluations."""
        self._w_jacobian = None
        self._cache = {}
        self._responses = {}
        self.counts = {"simulations": 0, "gradients": 0}

    # -- the numeric response --------------------------------------------------------------------
    def design_of(self, z) -> np.ndarray:
        """The design b (nb) of z."""
        return np.asarray(z, dtype=float)[self.layout.blocks["design"].slice]

    def response(self, z) -> NewmarkResponse:
        """Newmark response (N1)-(N3) at z (its control values, initial state and design)."""
        self.counts["simulations"] += 1
        z = np.asarray(z, dtype=float)
        q0, qd0 = self.initial_state_of(z)
        return integrate_newmark(
            self.problem.model,
            self.t,
            q0,
            qd0,
            self.nodal_forces(z),
            self.problem.parameters(self.design_of(z)),
            self.beta,
            self.gamma,
            self.newton_tol,
            self.newton_max_iter,
        )

    def clear_cache(self) -> None:
        """Forget the cached responses and evaluations (the next evaluation simulates)."""
        self._responses.clear()
        self._cache.clear()

    def _response_at(self, z) -> NewmarkResponse:
        """The response at z, cached on the last few theta (beta does not enter it)."""
        key = np.asarray(z, dtype=float)[: self.n_theta].tobytes()
        if key not in self._responses:
            if len(self._responses) > 8:
                self._responses.clear()
            self._responses[key] = self.response(z)
        return self._responses[key]

    def _w(self, response, z):
        values = {"q": response.q, "qd": response.qd, "qdd": response.qdd, "design": self.design_of(z)}
        if self.nu:
            values["u"] = response.u
        if self.has_peak:
            values["peak"] = z[self.n_theta :]
        return self.functions.layout.pack(values)

    def evaluated(self, z):
        """(response, w, cost, g) at z, cached on the last few z (optimizers ask repeatedly)."""
        z = np.asarray(z, dtype=float)
        key = z.tobytes()
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            response = self._response_at(z)
            entry = self._cache[key] = {"response": response, "w": self._w(response, z)}
            cost_terms, g = self.evaluate(z)
            entry.update({"cost": float(np.sum(cost_terms)), "g": np.asarray(g, dtype=float)})
        return self._cache[key]

    def functions_on(self, response, z):
        """(cost, g) of the functions at z on a given response (no simulation)."""
        cost_terms, g = self.functions.evaluate(self._w(response, z))
        return float(np.sum(cost_terms)), np.asarray(g, dtype=float)

    def values(self, z):
        """(cost, g) at z: one Newmark integration (cached)."""
        entry = self.evaluated(z)
        return entry["cost"], entry["g"]

    def start(self, design=None, evaluate_peak: bool = True):
        """z at a design (default the problem's start, clipped to the bounds), the control values at
        ``problem.force_start``, a free initial state at zero, and beta = max_j |r(t_j)|."""
        design = self.problem.design_start() if design is None else np.asarray(design, dtype=float)
        if design.shape != (self.nb,):
            raise ValueError(
                f"the starting design must have {self.nb} entries "
                f"({', '.join(self.problem.design_names)}); got shape {design.shape}"
            )
        values = {"design": design}
        if self.nu:
            values["controls"] = np.tile(self.problem.force_start[:, None], (1, self.control_t.size))
        z = np.clip(self.layout.pack(values), self.lbz, self.ubz)
        if self.has_peak:
            z[self.n_theta] = 0.0
        return self._with_peak(z) if evaluate_peak else z

    def _with_peak(self, z):
        """z with beta = max_j |r(t_j)| on its response (with a peak cost)."""
        if self.has_peak:
            r = self._response_at(z)
            z[self.n_theta] = float(np.max(np.abs(np.asarray(self.problem.cost.peak(r)))))
        return z

    def shooting_diagnosis(self, z) -> str:
        """Why the response at z may not simulate, in words: how far Newmark's recursion gets (the
        longest grid prefix that simulates, by bisection), the largest displacement reached there,
        and the largest real eigenvalue of the open-loop linearization along it (forces held,
        :func:`dynopt_lite.simulation.growth_rates`) with the factor exp(rate T) by which single
        shooting amplifies an error over the horizon."""
        from ..simulation import growth_rates

        z = np.asarray(z, dtype=float)
        q0, qd0 = (np.asarray(v, dtype=float) for v in self.initial_state_of(z))
        u, p = self.nodal_forces(z), self.problem.parameters(self.design_of(z))

        def prefix(k):
            forces = None if u is None else u[:, :k]
            args = (self.beta, self.gamma, self.newton_tol, self.newton_max_iter)
            return integrate_newmark(self.problem.model, self.t[:k], q0, qd0, forces, p, *args)

        good, bad, response = 1, self.nodes, None
        while bad - good > 1:
            middle = (good + bad) // 2
            try:
                response, good = prefix(middle), middle
            except NewmarkConvergenceError:
                bad = middle
        if response is None:
            return "the recursion fails in its first step"
        rates = growth_rates(self.problem, self.design_of(z), response.t, response.q, response.qd, response.u)
        rate = float(np.nanmax(rates)) if np.any(np.isfinite(rates)) else float("nan")
        reached = f"the recursion reaches t = {response.t[-1]:.3g} s with max |q| = {np.max(np.abs(response.q)):.3g}"
        if not np.isfinite(rate) or rate <= 0:
            return f"{reached}; no growing open-loop mode along it"
        return (
            f"single shooting replays the starting forces open loop: {reached}; the open-loop "
            f"linearization along it grows at up to {rate:.3g} 1/s, an amplification of errors by "
            f"about exp({rate:.3g} 1/s x {self.T:.3g} s) = {np.exp(rate * self.T):.2g} over the horizon"
        )

    # -- gradients (Section 4.2) ---------------------------------------------------------------
    def trace_functions(self):
        """Set up the sparse Jacobian of the functions of w: its pattern traced once by CasADi."""
        if self._w_jacobian is None:
            w_sym = ca.SX.sym("w", self.functions.layout.size)
            cost_terms, g = self.functions.evaluate(w_sym)
            self._n_cost_terms = cost_terms.numel()
            rows, cols = ca.jacobian(ca.vertcat(cost_terms, g), w_sym).sparsity().get_triplet()
            pattern = sp.csc_matrix(
                (np.ones(len(rows), dtype=bool), (rows, cols)), shape=(self._n_cost_terms + self.n_g, w_sym.numel())
            )
            self._w_jacobian = ComplexStepJacobian(
                lambda w: np.concatenate([np.ravel(v) for v in self.functions.evaluate(w)]), pattern
            )

    def _function_jacobian(self, w):
        """Sparse d[cost; g]/dw (m = 1 + n_g rows) by coloured complex steps."""
        self.trace_functions()
        J = self._w_jacobian(w).tocsr()
        # the functions psi: the cost (sum of its terms) and each constraint row
        return sp.vstack([sp.csr_matrix(J[: self._n_cost_terms].sum(axis=0)), J[self._n_cost_terms :]]).tocsr()

    def choose_method(self, method: str) -> str:
        check_choice("gradient", method, GRADIENT_METHODS)
        if method == "auto":
            return "direct" if self.n_theta <= 1 + self.n_g else "adjoint"
        return method

    def gradients(self, z, method: str = "auto"):
        """(cost, g, dcost/dz (nz), dg/dz (n_g, nz)) with the DSA ``method`` ("direct" or "adjoint")."""
        method = self.choose_method(method)
        entry = self.evaluated(z)
        if method not in entry:
            entry[method] = self._gradients(entry, method)
        return (entry["cost"], entry["g"]) + entry[method]

    def _theta_partials(self, partials):
        """R_theta (K, n, n_theta) in the layout's order: control values, initial state (zero: it
        enters through the start of the recursion), design."""
        K, n = self.nodes, self.n
        parts = []
        if self.nu:
            parts.append(control_partials(partials, self.W))
        if self.free_initial_state:
            parts.append(np.zeros((K, n, 2 * n)))
        parts.append(partials.b)
        return partials.with_parameters(np.concatenate(parts, axis=2))

    def _gradients(self, entry, method):
        self.counts["gradients"] += 1
        layout, K, n = self.functions.layout, self.nodes, self.n
        G = self._function_jacobian(entry["w"])  # (m, size of w), m = 1 + n_g
        columns = {name: G[:, b.slice] for name, b in layout.blocks.items()}
        partials = self._theta_partials(
            residual_partials(self.problem.model, entry["response"], self.problem.design_names)
        )
        blocks = self.layout.blocks
        if method == "direct":
            dq0 = dqd0 = None
            if self.free_initial_state:
                x0 = blocks["initial_state"].slice
                dq0, dqd0 = np.zeros((n, self.n_theta)), np.zeros((n, self.n_theta))
                dq0[:, x0] = np.eye(2 * n)[:n]
                dqd0[:, x0] = np.eye(2 * n)[n:]
            dq, dqd, dqdd = direct_sensitivities(partials, self.h, self.beta, self.gamma, dq0, dqd0)
            implicit = sum(
                np.asarray(columns[name] @ d.reshape(K * n, self.n_theta))
                for name, d in (("q", dq), ("qd", dqd), ("qdd", dqdd))
            )
        else:
            per_node = [columns[name].T.toarray().reshape(K, n, -1) for name in ("q", "qd", "qdd")]
            lam, q_pred_bar, qd_pred_bar = adjoint_variables(partials, *per_node, self.h, self.beta, self.gamma)
            implicit = -np.einsum("knb,knm->mb", partials.b, lam)
            if self.free_initial_state:
                x0 = blocks["initial_state"].slice
                implicit[:, x0] += np.hstack([q_pred_bar[0].T, qd_pred_bar[0].T])
        dz = np.zeros((G.shape[0], self.nz))
        dz[:, : self.n_theta] = implicit
        dz[:, blocks["design"].slice] += columns["design"].toarray()
        if self.nu:  # the functions' own dependence on the forces: G_u dU/dc, dU/dc = W (x) I_nu
            dz[:, blocks["controls"].slice] += np.asarray(columns["u"] @ np.kron(self.W, np.eye(self.nu)))
        if self.has_peak:
            dz[:, self.n_theta :] = columns["peak"].toarray()
        return dz[0], dz[1:]
