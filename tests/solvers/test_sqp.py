"""The library's own sparse SQP (``solver="sqp"``, :mod:`dynopt_lite.solvers.sqp`): convergence to
IPOPT's optimum, its iteration history and multipliers, and the statuses of a solve that stops."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.compare import solve_row
from dynopt_lite.examples.oscillator import ISOLATOR_DISPLACEMENT_LIMIT, isolator_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.guesses import trajectory_source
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
    source, design = trajectory_source(problem, "simulation")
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


def _isolator_qp():
    """The SQP's first QP on the isolator (TR, 51 points): the problem, the regularized Hessian and the
    QP's data at the starting point."""
    import casadi as ca

    from dynopt_lite.formulations import get_formulation
    from dynopt_lite.nlp import NLP
    from dynopt_lite.solvers import sqp

    problem = isolator_problem()
    transcription = get_formulation("tr")(problem, 51)
    source, design = trajectory_source(problem, "simulation")
    nlp = NLP(transcription, transcription.initial_guess(source, design))
    y = nlp.to_scaled(nlp.z0)
    scaled = sqp.ScaledNLP(nlp)
    solver = sqp.SQP(scaled, sqp.check_options({}))
    _, g, c, A = scaled.first(y, scaled.params)
    g, c = np.ravel(np.array(g)), np.ravel(np.array(c))
    working = np.zeros(scaled.m, dtype=bool)
    working[scaled.equality] = True
    delta, H = solver.regularized_hessian(y, np.zeros(scaled.m), A, working, 0.0)
    assert delta is not None
    return ca, solver, scaled, y, g, c, A, H


def test_working_set_step_gives_the_qp_solvers_step():
    ca, solver, scaled, y, g, c, A, H = _isolator_qp()
    d, mu_y, mu_g, _, ok, _, _ = solver.solve_qp(H, c, A, g, y, (np.zeros(scaled.n), np.zeros(scaled.m)))
    assert ok
    sides = solver.sides(mu_y, mu_g, 1.0)
    step = solver.working_set_step(H, c, A, g, y, sides, 1.0)
    assert step is not None
    d_ws, mu_y_ws, mu_g_ws, _ = step
    assert np.max(np.abs(d_ws - d)) <= 1e-6 * max(1.0, np.max(np.abs(d)))
    assert np.max(np.abs(mu_g_ws - mu_g)) <= 1e-5 * max(1.0, np.max(np.abs(mu_g)))
    # the step solves the QP's KKT conditions: stationarity and the working set's rows at their bounds
    residual = c + np.ravel(np.array(ca.mtimes(H, ca.DM(d_ws)))) + np.ravel(np.array(ca.mtimes(A.T, ca.DM(mu_g_ws))))
    assert np.max(np.abs(residual + mu_y_ws)) < 1e-7 * max(1.0, np.max(np.abs(c)))


def test_working_set_step_leaves_a_wrong_working_set():
    # every inequality row put on its upper bound: the multipliers' signs and the rows' bounds tell the
    # step to update the set; its answer is the QP solver's or none at all, never another point
    _, solver, scaled, y, g, c, A, H = _isolator_qp()
    d, mu_y, mu_g, _, ok, _, _ = solver.solve_qp(H, c, A, g, y, (np.zeros(scaled.n), np.zeros(scaled.m)))
    rows, bounds = solver.sides(mu_y, mu_g, 1.0)
    wrong = rows.copy()
    lbg, ubg = scaled.bounds[2:]
    upper = np.isfinite(ubg) & (lbg != ubg)
    assert np.any(upper & (rows == 0))
    wrong[upper] = 1
    step = solver.working_set_step(H, c, A, g, y, (wrong, bounds), 1.0)
    if step is not None:
        assert np.max(np.abs(step[0] - d)) <= 1e-6 * max(1.0, np.max(np.abs(d)))


def test_sqp_takes_working_set_steps_and_checks_complementarity(monkeypatch):
    from dynopt_lite.solvers import sqp

    problem = suspension_problem()
    captured = {}
    original = sqp.BuiltSQP.run

    def keep(self, *args, **kwargs):
        captured["raw"] = original(self, *args, **kwargs)
        return captured["raw"]

    monkeypatch.setattr(sqp.BuiltSQP, "run", keep)
    _, solution = solve_row(problem, "tr", "casadi", 201, "sqp", verify=False)
    assert solution.success, solution.message
    history = captured["raw"].history
    assert any(entry.get("qp_status") == "working_set" for entry in history)
    assert history[-1]["complementarity"] <= DEFAULTS["tol"] * max(1.0, history[-1]["penalty"])


def test_zero_pivot_warnings_of_the_ldl_are_dropped(capsys):
    import casadi as ca

    from dynopt_lite.solvers.sqp import zero_pivots_quiet

    singular = ca.DM([[0.0, 1.0], [1.0, 0.0]])
    ldl = ca.Linsol("singular", "ldl", singular.sparsity())
    ldl.sfact(singular)
    ldl.nfact(singular)
    assert "LDL factorization has zeros in D" in capsys.readouterr().err
    with zero_pivots_quiet():
        ldl.nfact(singular)
        print("another message", file=__import__("sys").stderr)
    err = capsys.readouterr().err
    assert "LDL factorization has zeros in D" not in err
    assert "another message" in err


def test_sqp_rejects_bad_new_options():
    with pytest.raises(ValueError, match="proximal"):
        dl.solve(isolator_problem(), "tr", 21, solver="sqp", proximal=-1.0)
    with pytest.raises(TypeError, match="working_set_step"):
        dl.solve(isolator_problem(), "tr", 21, solver="sqp", working_set_step="yes")


@pytest.mark.slow
@pytest.mark.parametrize("example, formulation, rel", [("gait", "hs", 1e-2), ("gait", "tr", 1e-2), ("arm", "hs", 2e-2)])
def test_sqp_solves_the_humans(example, formulation, rel):
    _, ipopt = solve_row(example, formulation, "casadi", None, "ipopt", verify=False)
    _, sqp = solve_row(example, formulation, "casadi", None, "sqp", verify=False)
    assert ipopt.success
    assert sqp.success and sqp.status == "converged", sqp.message
    assert sqp.cost == pytest.approx(ipopt.cost, rel=rel)


def test_sqp_solves_the_conventional_formulation():
    """The nested formulation has 3 variables and every displacement and peak row: the active rows can
    span the whole space, so the inertia test of the working set alone passes an indefinite Hessian,
    and a QP step can go uphill. The curvature test along the step and the proximal term keep the step
    a descent direction, and the SQP reaches IPOPT's optimum."""
    problem = isolator_problem()
    sqp_solution = dl.solve(problem, "conventional", 101, "casadi", "sqp")
    ipopt_solution = dl.solve(problem, "conventional", 101, "casadi", "ipopt")
    assert sqp_solution.success and sqp_solution.status == "converged", sqp_solution.message
    assert abs(sqp_solution.cost / ipopt_solution.cost - 1) < 1e-6
    for name in ("k", "c"):
        assert abs(sqp_solution.design[name] / ipopt_solution.design[name] - 1) < 1e-4


def test_sqp_package_modules_and_functions_are_small():
    """Each module of the SQP package reads in one sitting (under 400 lines) and no function or method
    in it is longer than 80 lines, so the loop reads as the package docstring's named steps."""
    import ast
    from pathlib import Path

    from dynopt_lite.solvers import sqp

    modules = sorted(Path(sqp.__file__).parent.glob("*.py"))
    assert {path.stem for path in modules} >= {"__init__", "options", "kkt", "qp", "merit", "loop", "report"}
    for path in modules:
        source = path.read_text()
        assert len(source.splitlines()) < 400, path.name
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                assert length <= 80, f"{path.name}: {node.name} has {length} lines"
