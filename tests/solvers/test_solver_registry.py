"""The one solver registry: every registered solver builds and runs on the isolator through the same
protocol, and ``help(dl.solve)`` lists the solvers of each backend from it."""

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.guesses import trajectory_source
from dynopt_lite.solvers import REGISTRY, SOLVER_OPTIONS, SOLVERS, Built, RawResult, WarmStart, solver_class


def _isolator_nlp(nodes=31, scaling=True):
    problem = isolator_problem()
    transcription = dl.formulations.get_formulation("tr")(problem, nodes)
    return transcription.make_nlp(transcription.initial_guess(*trajectory_source(problem, "simulation")), scaling)


@pytest.mark.parametrize("name", [n for n, cls in REGISTRY.items() if cls.kind == "optimizer"])
def test_every_optimizer_builds_and_runs_on_the_isolator_to_the_same_optimum(name):
    nlp = _isolator_nlp()
    built = solver_class(name, REGISTRY[name].backend)().build(nlp)
    assert isinstance(built, Built)
    raw = built.run(nlp.to_scaled(nlp.z0))
    assert isinstance(raw, RawResult) and raw.success, raw.message
    assert {"build_s", "run_s", "run_cpu_s"} <= set(raw.timings)
    reference = dl.solve(isolator_problem(), "tr", 31)
    cost = nlp.evaluate(nlp.from_scaled(raw.y))[0]
    assert abs(cost / reference.cost - 1) < 1e-4  # trust-constr stops at its gtol 1e-8
    # a second run of the same build, warm from the first optimum with its multipliers
    again = built.run(raw.y, WarmStart(raw.multipliers))
    assert again.success and abs(nlp.evaluate(nlp.from_scaled(again.y))[0] / cost - 1) < 1e-4


def test_newton_solves_the_square_system_of_the_simulation():
    solution = dl.simulate_formulation(isolator_problem(), "newmark", 41)
    assert solution.success and solution.solver == "newton" and solution.backend == "scipy"
    assert "run_s" in solution.stats["timings"]


def test_help_of_solve_lists_the_solvers_of_each_backend():
    text = dl.solve.__doc__
    for backend, names in SOLVERS.items():
        assert f"{backend}:" in text
        for name in names:
            assert repr(name) in text and REGISTRY[name].summary in text


def test_the_harness_and_solve_use_the_solver_classes_defaults():
    from dynopt_lite.compare import SOLVER_OPTIONS as harness_options

    assert harness_options is SOLVER_OPTIONS
    assert SOLVER_OPTIONS["ipopt"] == solver_class("ipopt").defaults
    plain = dl.solve(isolator_problem(), "tr", 31)
    explicit = dl.solve(isolator_problem(), "tr", 31, **SOLVER_OPTIONS["ipopt"])
    assert plain.cost == explicit.cost and np.array_equal(plain.z, explicit.z)


def test_the_scipy_path_reports_its_evaluations_through_the_interface():
    solution = dl.solve(isolator_problem(), "tr", 21, "scipy", "trust-constr")
    for name in ("cost", "constraints", "cost_gradient", "constraint_jacobian", "lagrangian_hessian"):
        assert solution.stats["solver_stats"][f"{name}_calls"] > 0
        assert solution.stats["timings"][f"{name}_s"] >= 0.0


def test_a_square_solver_is_not_an_optimizer_of_solve():
    with pytest.raises(ValueError, match="solver for backend 'scipy' must be one of"):
        dl.solve(isolator_problem(), "tr", 21, "scipy", "newton")
