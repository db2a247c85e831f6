"""The library's own sparse SQP (``solver="sqp"``, :mod:`dynopt_lite.solvers.sqp`): convergence to
IPOPT's optimum, its iteration history and multipliers, and the statuses of a solve that stops."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.compare import solve_row
from dynopt_lite.examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT, isolator_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.solvers import SOLVERS
from dynopt_lite.solvers.sqp import DEFAULTS

SIMULTANEOUS = ("tr", "hs", "cd", "newmark", "hermite", "spline")


@pytest.mark.parametrize("formulation", SIMULTANEOUS)
def test_sqp_reaches_the_ipopt_optimum_on_the_isolator(formulation):
    ipopt = dl.solve(isolator_problem(), formulation, 51, solver="ipopt")
    sqp = dl.solve(isolator_problem(), formulation, 51, solver="sqp")
    assert ipopt.success and sqp.success, sqp.message
    assert sqp.status == "converged"
    assert sqp.cost == pytest.approx(ipopt.cost, rel=1e-4)
    for name in ipopt.design:
        assert sqp.design[name] == pytest.approx(ipopt.design[name], rel=1e-3)


def test_sqp_history_and_multipliers():
    from dynopt_lite.formulations import get_formulation
    from dynopt_lite.nlp import NLP
    from dynopt_lite.solvers import casadi_backend, sqp

    problem = isolator_problem()
    transcription = get_formulation("tr")(problem, 51)
    source, design = dl.api._trajectory_source(problem, "simulation")
    nlp = NLP(transcription, transcription.initial_guess(source, design))
    y0 = nlp.to_scaled(nlp.z0)
    raw = sqp.solve(nlp, y0)
    assert raw.success and raw.status == "converged"
    assert len(raw.history) == raw.iterations + 1
    first, last = raw.history[0], raw.history[-1]
    for key in (
        "objective",
        "primal_infeasibility",
        "dual_infeasibility",
        "step_length",
        "merit",
        "active_set_changes",
        "regularization",
        "time_qp_s",
    ):
        assert key in first, key
    assert last["primal_infeasibility"] <= DEFAULTS["constr_viol_tol"]
    assert last["dual_infeasibility"] < first["dual_infeasibility"]
    # the multipliers agree with IPOPT's (CasADi's sign convention, scaled NLP)
    ipopt = casadi_backend.solve(nlp, "ipopt", y0, {})
    lam_y, lam_g = raw.multipliers
    assert lam_g.shape == ipopt.multipliers[1].shape and lam_y.shape == ipopt.multipliers[0].shape
    scale = np.max(np.abs(ipopt.multipliers[1]))
    assert np.max(np.abs(lam_g - ipopt.multipliers[1])) < 1e-3 * scale


def test_sqp_on_the_suspension_at_a_small_grid():
    problem = suspension_problem()
    _, ipopt = solve_row(problem, "cd", "casadi", 201, "ipopt", verify=False)
    _, sqp = solve_row(problem, "cd", "casadi", 201, "sqp", verify=False)
    assert ipopt.success and sqp.success, sqp.message
    assert sqp.cost == pytest.approx(ipopt.cost, rel=1e-3)


def test_sqp_iteration_limit_is_reported():
    solution = dl.solve(isolator_problem(), "tr", 51, solver="sqp", max_iter=2)
    assert not solution.success
    assert solution.status == "iteration_limit"
    assert solution.stats["iterations"] == 2
    assert "iteration" in solution.message


def test_sqp_time_limit_is_reported():
    solution = dl.solve(isolator_problem(), "tr", 51, solver="sqp", max_wall_time=1e-9)
    assert not solution.success
    assert solution.status == "time_limit"


def test_sqp_reports_an_infeasible_problem():
    # the initial displacement is three times the displacement limit: no trajectory meets both
    problem = isolator_problem().replace(initial_state=([3 * ISOLATOR_DISPLACEMENT_LIMIT], [0.0]))
    solution = dl.solve(problem, "tr", 41, solver="sqp", initial_guess="interpolation")
    assert not solution.success
    assert solution.status == "infeasible"
    assert "worst violated groups: initial_state" in solution.message


def test_sqp_rejects_unknown_options():
    with pytest.raises(ValueError, match="max_itr.*allowed: max_iter"):
        dl.solve(isolator_problem(), "tr", 21, solver="sqp", max_itr=5)
    with pytest.raises(ValueError, match="qpsol"):
        dl.solve(isolator_problem(), "tr", 21, solver="sqp", qpsol="no_such_qp_solver")


def test_sqp_is_a_solver_of_the_casadi_backend():
    assert "sqp" in SOLVERS["casadi"]
