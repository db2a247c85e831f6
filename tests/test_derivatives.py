"""The SciPy path's derivatives (coloured complex steps, differenced gradients) against CasADi's AD."""
import casadi as ca
import numpy as np
import pytest

from dynopt_lite.api import _trajectory_source
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.formulations import get_formulation
from dynopt_lite.nlp import NLP


@pytest.mark.parametrize("formulation", ["tr", "hs", "cd", "newmark"])
def test_sparse_jacobian_and_hessian_match_casadi(formulation):
    problem = isolator_problem()
    tr = get_formulation(formulation)(problem, 21)
    source, design = _trajectory_source(problem, "simulation")
    nlp = NLP(tr, tr.initial_guess(source, design), scaling=True)
    y, f, g = nlp.casadi_problem()
    rng = np.random.default_rng(0)
    y0 = nlp.to_scaled(nlp.z0) * (1 + 0.05 * rng.standard_normal(nlp.n_z))
    lam = rng.standard_normal(nlp.n_g)
    jac = ca.Function("J", [y], [ca.jacobian(g, y)])(y0).full()
    lag = ca.Function("H", [y], [ca.hessian(0.7 * f + ca.dot(ca.DM(lam), g), y)[0]])(y0).full()
    grad = ca.Function("G", [y], [ca.gradient(f, y)])(y0).full().ravel()
    numeric = nlp.numeric()
    np.testing.assert_allclose(numeric.constraint_jacobian(y0).toarray(), jac, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(numeric.cost_gradient(y0), grad, rtol=1e-12, atol=1e-12)
    H = numeric.lagrangian_hessian(y0, 0.7, lam).toarray()
    scale = np.max(np.abs(lag))
    assert np.max(np.abs(H - lag)) < 1e-7 * scale


def test_colouring_uses_few_evaluations():
    problem = isolator_problem()
    tr = get_formulation("tr")(problem, 201)
    source, design = _trajectory_source(problem, "simulation")
    nlp = NLP(tr, tr.initial_guess(source, design))
    jacobian = nlp.numeric().jacobian_unscaled
    assert nlp.n_z > 400
    assert jacobian.n_colours <= 12
