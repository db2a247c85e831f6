"""Conventional formulation: Newmark response, design sensitivity analysis, and the nested optimum."""

import os
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import dynopt_lite
from dynopt_lite import xp
from dynopt_lite.examples.oscillator import isolator_problem, simulation_problem
from dynopt_lite.formulations.conventional import Conventional, design_gradients, newmark_response
from dynopt_lite.models import Model, oscillator_exact
from dynopt_lite.problem import BoundaryCondition, Cost, DesignConstraint, DesignVariable, PathConstraint, Problem


def relative_error(J, reference):
    return np.linalg.norm(J - reference) / np.linalg.norm(reference)


def stacked(gradients):
    return np.vstack([gradients.cost_gradient, gradients.constraint_jacobian])


class CoupledNonlinear(Model):
    """Two DOF, nonlinear in q (cubic spring, configuration-dependent and non-symmetric mass matrix),
    gyroscopic coupling (non-symmetric R_qd) and one force: exercises every transpose of the DSA."""

    name = "coupled_nonlinear"
    coordinate_names = ("q1", "q2")
    force_names = ("u",)

    def __init__(self):
        self.parameters = {"m1": 1.0, "m2": 0.5, "c": 0.3, "k1": 4.0, "k2": 2.0, "k3": 3.0, "G": 0.4}

    def residual(self, t, q, qd, qdd, u, p):
        forcing = xp.sin(3.0 * xp.constant(t, q))
        r1 = (
            p["m1"] * qdd[0, :]
            + p["c"] * qd[0, :]
            + p["k1"] * q[0, :]
            + p["k3"] * q[0, :] ** 3
            + p["k2"] * (q[0, :] - q[1, :])
            + p["G"] * qd[1, :]
            - forcing
            - u[0, :]
        )
        r2 = (
            p["m2"] * qdd[1, :]
            + 0.3 * xp.sin(q[0, :]) * qdd[0, :]
            + p["c"] * qd[1, :]
            + p["k2"] * (q[1, :] - q[0, :])
            - p["G"] * qd[0, :]
        )
        return xp.stack([r1, r2], like=q)


def coupled_problem():
    """Integral, terminal and peak cost; path, design and final-state constraints; a fixed force."""
    return Problem(
        CoupledNonlinear(),
        3.0,
        design=[
            DesignVariable("k2", 0.5, 5.0, 2.0),
            DesignVariable("c", 0.05, 1.0, 0.3),
            DesignVariable("m2", 0.2, 2.0, 0.5),
        ],
        initial_state=([0.3, -0.1], [0.0, 0.5]),
        force_start=[0.2],
        # (returned through xp.concat: a plain list [qT[1]] is lost when the base class traces it)
        boundary_conditions=[BoundaryCondition("final_q2", lambda q0, v0, qT, vT, p: xp.concat([qT[1]]), 1, -1.0, 1.0)],
        design_constraints=[DesignConstraint("stiffness_over_mass", lambda p: [p["k2"] / p["m2"]], 0.0, 20.0)],
        path_constraints=[
            PathConstraint("relative_displacement", lambda r: r.q[0, :] - r.q[1, :], -1.0, 1.0),
            PathConstraint("accelerations", lambda r: r.qdd, -20.0, 20.0, size=2),
        ],
        cost=Cost(
            integral=lambda r: r.qd[0, :] ** 2 + r.p["c"] * r.qd[1, :] ** 2,
            terminal=lambda qT, vT, p: qT[0] ** 2,
            peak=lambda r: r.q[1, :],
            peak_name="peak_q2",
        ),
        name="coupled",
    )


# -- the simulation ------------------------------------------------------------------------------
def test_newmark_average_acceleration_is_second_order():
    problem = simulation_problem()
    p = problem.model.parameters
    errors = []
    for nodes in (101, 201, 401):
        response = newmark_response(problem, nodes=nodes)
        q, qd, _ = oscillator_exact(response.t, 0.1, -0.2, p["m"], p["c"], p["k"], p["F0"], p["omega"])
        errors.append(max(np.max(np.abs(response.q[0] - q)), np.max(np.abs(response.qd[0] - qd))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.1), orders


def test_newmark_satisfies_the_equations_of_motion_at_every_node():
    problem = coupled_problem()
    response = newmark_response(problem, nodes=61)
    residual = problem.model.residual(response.t, response.q, response.qd, response.qdd, response.u, response.p)
    assert np.max(np.abs(residual)) < 1e-10
    assert np.all(response.newton_iterations[1:] >= 2)  # nonlinear: Newton iterates
    np.testing.assert_allclose(response.u, 0.2)  # forces fixed at force_start


# -- design sensitivity analysis ------------------------------------------------------------------
@pytest.mark.parametrize("make_problem, nodes", [(isolator_problem, 51), (coupled_problem, 41)])
def test_direct_and_adjoint_match_central_differences(make_problem, nodes):
    problem = make_problem()
    reference = stacked(design_gradients(problem, nodes=nodes, method="fd"))
    direct = design_gradients(problem, nodes=nodes, method="direct")
    adjoint = design_gradients(problem, nodes=nodes, method="adjoint")
    assert relative_error(stacked(direct), reference) <= 1e-6
    assert relative_error(stacked(adjoint), reference) <= 1e-6
    assert relative_error(stacked(adjoint), stacked(direct)) <= 1e-12
    assert direct.simulations == adjoint.simulations == 1


def test_symbolic_recursion_matches_the_numeric_one():
    """The CasADi path's Newmark recursion (fixed Newton steps, AD) against the numeric one (DSA)."""
    problem = coupled_problem()
    conv = Conventional(problem, 41)
    z = conv.start()
    steps = conv.newton_steps()
    assert steps > 1  # nonlinear model: more than one step
    z_sym = ca.SX.sym("z", conv.nz)
    f_sym, g_sym = conv.symbolic(z_sym, steps)
    evaluate = ca.Function("fg", [z_sym], [f_sym, g_sym, ca.jacobian(ca.vertcat(f_sym, g_sym), z_sym)])
    f, g, J = (np.array(v) for v in evaluate(z))
    cost, constraints, cost_gradient, jacobian = conv.gradients(z, "direct")
    assert abs(f.item() - cost) < 1e-10
    np.testing.assert_allclose(np.ravel(g), constraints, atol=1e-10)
    assert relative_error(J, np.vstack([cost_gradient, jacobian])) < 1e-9
    assert Conventional(isolator_problem(), 21).newton_steps() == 1  # linear model: one step exact


def test_gradient_method_choice_and_bad_input():
    conv = Conventional(isolator_problem(), 21)
    assert conv.choose_method("auto") == "direct"  # 2 design variables, 1 + 63 functions
    with pytest.raises(ValueError, match="gradient"):
        conv.choose_method("reverse")
    # without a given initial state, the initial state is a variable (single shooting)
    assert "initial_state" in Conventional(isolator_problem().replace(initial_state=None), 21).layout.blocks
    with pytest.raises(ValueError, match="design variables"):
        dynopt_lite.solve(simulation_problem(), "conventional", backend="scipy", solver="slsqp")
    with pytest.raises(ValueError, match="beta"):
        Conventional(isolator_problem(), 21, beta=0.7)


# -- the nested optimum against the simultaneous TR optimum (tr_optimum: tests/formulations/conftest.py) ---


def test_tr_trajectory_is_the_newmark_response_of_its_design(tr_optimum):
    """TR (5.1) on its optimal design reproduces Newmark average acceleration (N1)-(N3) exactly."""
    response = newmark_response(isolator_problem(), tr_optimum.design_vector, nodes=101)
    for mine, theirs in ((response.q, tr_optimum.q), (response.qd, tr_optimum.qd), (response.qdd, tr_optimum.qdd)):
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-11)


@pytest.mark.parametrize("backend, solver", [("scipy", "slsqp"), ("casadi", "ipopt"), ("casadi", "sqpmethod")])
def test_conventional_reaches_the_tr_optimum(tr_optimum, backend, solver):
    """TR with accelerations as variables is Newmark average acceleration: same discrete optimum."""
    solution = dynopt_lite.solve(isolator_problem(), "conventional", nodes=101, backend=backend, solver=solver)
    assert solution.success, solution.message
    np.testing.assert_allclose(solution.design_vector, tr_optimum.design_vector, rtol=1e-6)
    assert abs(solution.cost - tr_optimum.cost) <= 1e-6 * tr_optimum.cost
    np.testing.assert_allclose(solution.q, tr_optimum.q, atol=1e-6)
    assert solution.stats["n_variables"] == 3 and solution.stats["peak_index"] == 2
    assert solution.z[solution.stats["peak_index"]] == pytest.approx(solution.cost, rel=1e-6)
    check = solution.verify()
    assert check.peak == pytest.approx(tr_optimum.verify().peak, rel=1e-5)


def test_trust_constr_agrees_with_slsqp_on_a_coarse_grid():
    slsqp = dynopt_lite.solve(isolator_problem(), "conventional", nodes=41, backend="scipy", solver="slsqp")
    trust = dynopt_lite.solve(
        isolator_problem(),
        "conventional",
        nodes=41,
        backend="scipy",
        solver="trust-constr",
        formulation_options={"gradient": "adjoint"},
    )
    assert slsqp.success and trust.success, trust.message
    assert trust.cost == pytest.approx(slsqp.cost, rel=1e-5)
    np.testing.assert_allclose(trust.design_vector, slsqp.design_vector, rtol=1e-4)


def test_failed_solve_names_the_violated_groups():
    """|q| <= 1 cm cannot hold for any design in the bounds: the message names the group."""
    solution = dynopt_lite.solve(
        isolator_problem(displacement_limit=0.01), "conventional", nodes=41, backend="scipy", solver="slsqp"
    )
    assert not solution.success
    assert "displacement by" in solution.message
    assert solution.worst_violations()[0][0] == "displacement"


# -- the one seam: the same options, scaling rule and default solver as every formulation -------------
def test_initial_guess_and_scaling_reach_the_conventional_formulation(tr_optimum):
    cold = dynopt_lite.solve(isolator_problem(), "conventional", nodes=101, backend="scipy")
    warm = dynopt_lite.solve(isolator_problem(), "conventional", nodes=101, backend="scipy", initial_guess=tr_optimum)
    unscaled = dynopt_lite.solve(isolator_problem(), "conventional", nodes=101, backend="scipy", scaling=False)
    assert cold.solver == "slsqp"  # the default rule: no exact Hessian, SLSQP
    assert cold.success and warm.success and unscaled.success
    assert warm.stats["iterations"] < cold.stats["iterations"]
    assert warm.cost == pytest.approx(cold.cost, rel=1e-6)
    assert unscaled.cost == pytest.approx(cold.cost, rel=1e-5)
    with pytest.raises(ValueError, match="initial_guess for formulation 'conventional'"):
        dynopt_lite.solve(isolator_problem(), "conventional", 21, initial_guess=tr_optimum.interpolant)


def test_conventional_and_simultaneous_nlps_share_the_scaling_rule():
    """One rule (nlp.choose_scaling) for both NLPs: the simultaneous design by its bound magnitude, the
    nested design (solved by quasi-Newton methods) by its starting magnitude, the peak bound by its
    start in both."""
    from dynopt_lite.formulations import formulation_entry
    from dynopt_lite.guesses import trajectory_source

    problem = isolator_problem()
    conv = formulation_entry("conventional")(problem, 41)
    nested = conv.make_nlp(conv.start())
    tr = formulation_entry("tr")(problem, 41)
    simultaneous = tr.make_nlp(tr.initial_guess(*trajectory_source(problem, "simulation")))
    design, peak = tr.layout.blocks["design"], tr.layout.blocks["peak"]
    np.testing.assert_array_equal(nested.s_z[: conv.nb], np.abs(nested.z0[: conv.nb]))
    bound_magnitude = np.maximum(np.abs(design.lower), np.abs(design.upper))
    np.testing.assert_array_equal(simultaneous.s_z[design.slice], bound_magnitude)
    assert nested.s_z[conv.nb] == nested.z0[conv.nb] > 0
    assert simultaneous.s_z[peak.slice][0] == simultaneous.z0[peak.slice][0]


SLSQP_SCRIPT = """
import dynopt_lite as dl
from dynopt_lite.examples.suspension import suspension_problem
s = dl.solve(
    suspension_problem(horizon=0.6), "conventional", 33, backend="scipy", solver="slsqp",
    blas_threads=None,
)
print(s.success, s.status, repr(s.cost))
"""


def test_conventional_slsqp_gives_one_optimum_whatever_the_blas_threads():
    """The short suspension by SLSQP, in fresh processes with 1, 2 and 4 OpenBLAS threads and the
    library's own limit of SLSQP's BLAS threads lifted (``blas_threads=None``): converged, one cost
    (the summation order of BLAS changes round-off only)."""
    costs = []
    for threads in ("1", "2", "4"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        out = subprocess.run(
            [sys.executable, "-c", SLSQP_SCRIPT], env=env, capture_output=True, text=True, check=True, timeout=300
        ).stdout.split()
        assert out[:2] == ["True", "converged"], (threads, out)
        costs.append(float(out[2]))
    assert max(costs) - min(costs) < 1e-6 * min(costs), costs


def test_the_conventional_formulation_is_a_transcription_whose_node_values_are_the_recursion():
    """No trajectory blocks and no defect rows; the node values of a numeric z are the Newmark
    response at its design, and the symbolic recursion's functions equal the numeric ones."""
    import casadi as ca

    from dynopt_lite.formulations import formulations_with, step_map_formulation
    from dynopt_lite.formulations.base import Transcription

    problem = isolator_problem()
    conv = Conventional(problem, 41)
    assert isinstance(conv, Transcription)
    assert list(conv.layout.blocks) == ["design", "peak"]
    assert all(group.kind != "dynamics" for group in conv.groups)
    assert "initial_state" not in [group.name for group in conv.groups]
    assert "conventional" not in formulations_with("simultaneous") and step_map_formulation("conventional") == "newmark"
    z = conv.start()
    q, qd, qdd, _ = conv.node_values(z, conv.design_values(z))
    response = newmark_response(problem, z[: conv.nb], 41)
    np.testing.assert_allclose(q, response.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(qdd, response.qdd, rtol=0, atol=1e-12)
    cost, g = conv.values(z)
    z_sym = ca.SX.sym("z", conv.nz)
    f_sym, g_sym = conv.symbolic(z_sym, conv.newton_steps())
    numbers = ca.Function("functions", [z_sym], [f_sym, g_sym])(z)
    assert abs(float(numbers[0]) - cost) < 1e-12 * max(1.0, abs(cost))
    np.testing.assert_allclose(np.ravel(np.array(numbers[1])), g, rtol=1e-10, atol=1e-10)
    assert set(conv.constraint_values(z)) == {group.name for group in conv.groups}
