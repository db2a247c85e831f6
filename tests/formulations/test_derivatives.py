"""The SciPy path's derivatives: the complex-step engine against CasADi's AD, the compiled engine (the
SciPy solve's default) against the complex-step engine, and the augmented-system factorization of
trust-constr against SciPy's own."""

import casadi as ca
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize._trustregion_constr import projections

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.formulations import get_formulation
from dynopt_lite.guesses import trajectory_source
from dynopt_lite.nlp import DERIVATIVES, NLP
from dynopt_lite.solvers.augmented_system import Projections, QuasiDefiniteAugmentedSystem


def _nlp(problem, formulation, nodes, parameters=()):
    transcription = get_formulation(formulation)(problem, nodes)
    source, design = trajectory_source(problem, "simulation")
    return NLP(transcription, transcription.initial_guess(source, design), scaling=True, parameters=parameters)


def _random_point(nlp, seed=0):
    rng = np.random.default_rng(seed)
    y = nlp.to_scaled(nlp.z0) * (1 + 0.05 * rng.standard_normal(nlp.n_z)) + 0.01 * rng.standard_normal(nlp.n_z)
    return y, rng.standard_normal(nlp.n_g)


@pytest.mark.parametrize("formulation", ["tr", "hs", "cd", "newmark"])
def test_sparse_jacobian_and_hessian_match_casadi(formulation):
    nlp = _nlp(isolator_problem(), formulation, 21)
    y, f, g = nlp.casadi_problem()
    y0, lam = _random_point(nlp)
    jac = ca.Function("J", [y], [ca.jacobian(g, y)])(y0).full()
    lag = ca.Function("H", [y], [ca.hessian(0.7 * f + ca.dot(ca.DM(lam), g), y)[0]])(y0).full()
    grad = ca.Function("G", [y], [ca.gradient(f, y)])(y0).full().ravel()
    for derivatives in DERIVATIVES:
        numeric = nlp.numeric(derivatives)
        np.testing.assert_allclose(numeric.constraint_jacobian(y0).toarray(), jac, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(numeric.cost_gradient(y0), grad, rtol=1e-12, atol=1e-12)
        H = numeric.lagrangian_hessian(y0, 0.7, lam).toarray()
        # complex-step: differenced gradients, O(step) round-off; compiled: AD, round-off only
        tolerance = 1e-7 if derivatives == "complex-step" else 1e-13
        assert np.max(np.abs(H - lag)) < tolerance * np.max(np.abs(lag)), derivatives


@pytest.mark.parametrize("formulation", ["tr", "hs", "cd", "newmark", "hermite", "spline"])
def test_compiled_engine_matches_complex_step_engine_on_the_suspension(formulation):
    nlp = _nlp(suspension_problem(), formulation, 11)
    y0, lam = _random_point(nlp, seed=1)
    compiled, reference = nlp.numeric("compiled"), nlp.numeric("complex-step")
    assert compiled is nlp.numeric("compiled") and compiled is not reference
    assert compiled.cost(y0) == pytest.approx(reference.cost(y0), rel=1e-13)
    np.testing.assert_allclose(compiled.constraints(y0), reference.constraints(y0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled.cost_gradient(y0), reference.cost_gradient(y0), rtol=1e-12, atol=1e-13)
    J_c, J_r = compiled.constraint_jacobian(y0), reference.constraint_jacobian(y0)
    assert abs(J_c - J_r).max() <= 1e-12 * abs(J_r).max()
    z0 = nlp.from_scaled(y0)
    stacked_c, stacked_r = compiled.jacobian_unscaled(z0), reference.jacobian_unscaled(z0)
    assert stacked_c.shape == stacked_r.shape == (nlp.n_f + nlp.n_g, nlp.n_z)
    assert abs(stacked_c - stacked_r).max() <= 1e-12 * abs(stacked_r).max()
    for weight in (0.0, 1.3):
        H_c, H_r = compiled.lagrangian_hessian(y0, weight, lam), reference.lagrangian_hessian(y0, weight, lam)
        assert (H_c - H_c.T).count_nonzero() == 0  # exactly symmetric
        # the differenced Hessian agrees to a few parts in a million (its step is taken in SI units,
        # against stiffnesses of order 1e4 N/m); the compiled one is CasADi's AD (first test)
        assert abs(H_c - H_r).max() <= 1e-5 * abs(H_c).max(), weight
        # the compiled Hessian stays inside the traced pattern
        assert not (sp.csr_matrix(H_c, dtype=bool) > sp.csr_matrix(nlp.hess_pattern, dtype=bool)).count_nonzero()


def test_compiled_engine_reads_the_nlp_parameters_of_a_rebound_problem():
    nlp = _nlp(suspension_problem(), "tr", 11, parameters=("h", "v"))
    other = nlp.rebind(get_formulation("tr")(suspension_problem(h=0.08, v=12.0), 11))
    assert not np.allclose(other.parameter_values(), nlp.parameter_values())
    y0, lam = _random_point(other, seed=2)
    compiled, reference = other.numeric("compiled"), other.numeric("complex-step")
    np.testing.assert_allclose(compiled.constraints(y0), reference.constraints(y0), rtol=1e-12, atol=1e-12)
    assert not np.allclose(compiled.constraints(y0), nlp.numeric("compiled").constraints(y0))
    H_c, H_r = compiled.lagrangian_hessian(y0, 1.0, lam), reference.lagrangian_hessian(y0, 1.0, lam)
    assert abs(H_c - H_r).max() <= 1e-5 * abs(H_c).max()


def test_derivative_engine_is_validated():
    nlp = _nlp(isolator_problem(), "tr", 11)
    with pytest.raises(ValueError, match="derivatives must be one of 'compiled', 'complex-step'"):
        nlp.numeric("finite-differences")
    with pytest.raises(ValueError, match="derivatives"):
        dl.solve(isolator_problem(), "tr", 11, "scipy", derivatives="exact")


def test_both_engines_and_both_factorizations_reach_the_same_optimum():
    problem = isolator_problem()
    runs = {
        "compiled": dl.solve(problem, "tr", 31, "scipy", "trust-constr"),
        "complex-step": dl.solve(problem, "tr", 31, "scipy", "trust-constr", derivatives="complex-step"),
        "scipy factorization": dl.solve(
            problem, "tr", 31, "scipy", "trust-constr", factorization_method="AugmentedSystem"
        ),
    }
    reference = dl.solve(problem, "tr", 31, "casadi", "ipopt")
    for label, solution in runs.items():
        assert solution.success, (label, solution.message)
        assert abs(solution.cost / reference.cost - 1) < 1e-3, label
    assert runs["compiled"].cost == pytest.approx(runs["complex-step"].cost, rel=1e-6)
    assert runs["compiled"].cost == pytest.approx(runs["scipy factorization"].cost, rel=1e-6)
    slsqp = dl.solve(problem, "tr", 31, "scipy", "slsqp")
    assert slsqp.success and abs(slsqp.cost / reference.cost - 1) < 1e-6


def _jacobian_with_dense_columns(m, n, dense, seed):
    rng = np.random.default_rng(seed)
    A = sp.random(m, n, density=3.0 / n, random_state=seed, format="lil")
    A[np.arange(m), np.arange(m)] = 1.0 + rng.random(m)  # full row rank
    A[:, n - dense :] = rng.standard_normal((m, dense))  # design-like columns touching every row
    return sp.csc_matrix(A)


def test_augmented_system_projections_match_scipys():
    m, n = 120, 200
    A = _jacobian_with_dense_columns(m, n, 4, seed=3)
    ours = Projections()(A, m, n, 1e-12, 3, 1e-15)
    theirs = projections.augmented_system_projections(A, m, n, 1e-12, 3, 1e-15)
    rng = np.random.default_rng(4)
    x, v = rng.standard_normal(n), rng.standard_normal(m)
    for a, b, argument in zip(ours, theirs, (x, x, v)):
        np.testing.assert_allclose(a(argument), b(argument), rtol=1e-10, atol=1e-12)
    null_space = ours[0](x)
    assert np.max(np.abs(A @ null_space)) < 1e-12 * np.max(np.abs(x))


def test_quasi_definite_solve_is_exact_after_refinement():
    m, n = 60, 90
    A = _jacobian_with_dense_columns(m, n, 3, seed=5)
    system = QuasiDefiniteAugmentedSystem(A)
    K = sp.block_array([[sp.eye_array(n), A.T], [A, None]], format="csc")
    rhs = np.random.default_rng(6).standard_normal(n + m)
    x = system.solve(rhs)
    assert np.max(np.abs(K @ x - rhs)) < 1e-12 * np.max(np.abs(rhs))
    np.testing.assert_allclose(x, sp.linalg.spsolve(K, rhs), rtol=1e-9, atol=1e-12)


def test_colouring_uses_few_evaluations():
    problem = isolator_problem()
    tr = get_formulation("tr")(problem, 201)
    source, design = trajectory_source(problem, "simulation")
    nlp = NLP(tr, tr.initial_guess(source, design))
    jacobian = nlp.numeric("complex-step").jacobian_unscaled
    assert nlp.numeric() is nlp.numeric("complex-step")
    assert nlp.n_z > 400
    assert jacobian.n_colours <= 12
