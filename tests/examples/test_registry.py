"""Registering a new worked example: a cart-pole swing-up (the model residual, problem and guess of
:mod:`dynopt_lite.examples.cartpole`, written as a user writes a new problem) joins the registry with
one :class:`~dynopt_lite.examples.registry.Example` record, then ``dynopt-lite solve`` and ``compare``
on it in-process; and the registry's own rules.

    minimize integral_0^T F^2 dt  from rest hanging at x = 0 to rest upright at x = d,
    |F| <= 20 N, |x(t_j)| <= 2 m.
"""

import json

import numpy as np
import pytest

from dynopt_lite.cli import main
from dynopt_lite.compare import default_nodes, registered_name, solve_row
from dynopt_lite.examples import EXAMPLES, Example, Parameter, example_of, register, unregister
from dynopt_lite.examples.cartpole import CART_LIMIT, CartPole, swing_up_guess, swing_up_problem

NODES = "21"
#: the grid of the compare test: on 21 points CD's quadrature of F^2 is 5.3 % above the integral along
#: its own force interpolant, so the verdict refutes its cost there; on 41 points TR and CD verify
COMPARE_NODES = "41"


CARTPOLE = Example(
    name="cartpole",
    build=swing_up_problem,
    problem_name="cartpole_swing_up",
    default_nodes=21,
    description="cart-pole swing-up (the registration test's example)",
    initial_guess=swing_up_guess,
    formulation_options={"tr": {"accelerations": "variables"}, "hs": {"accelerations": "variables"}},
    group_limits=lambda problem: {"cart_position": CART_LIMIT},
    table_note="cost in N^2 s; re-sim: the optimal force re-simulated open loop",
    parameters=(Parameter("pole_length", "--pole-length", "m", 0.5, 0.2, 1.0, "the pole length"),),
)


@pytest.fixture
def cartpole():
    register(CARTPOLE)  # the one registry line of a new example
    yield CARTPOLE
    unregister("cartpole")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_model_is_one_residual_for_numpy_and_casadi():
    """The residual at rest upright is zero, and the hanging pendulum's small-angle frequency follows."""
    model = CartPole()
    q = np.array([[0.3], [np.pi]])
    zero = np.zeros((2, 1))
    np.testing.assert_allclose(
        model.residual(np.zeros(1), q, zero, zero, np.zeros((1, 1)), model.parameters), 0.0, atol=1e-12
    )
    import casadi as ca

    symbols = [ca.SX.sym(name, 2, 1) for name in ("q", "qd", "qdd")] + [ca.SX.sym("u", 1, 1)]
    symbolic = model.residual(np.zeros(1), *symbols, model.parameters)
    evaluate = ca.Function("r", symbols, [symbolic])
    values = [np.array([[0.1], [0.2]]), np.array([[0.3], [-0.4]]), np.array([[0.5], [0.6]]), np.array([[1.5]])]
    numeric = model.residual(np.zeros(1), *values, model.parameters)
    np.testing.assert_allclose(np.asarray(evaluate(*values)), numeric, rtol=1e-14)


def test_solve_the_registered_example(cartpole, capsys):
    code, out, err = run(capsys, "solve", "cartpole", "-f", "hs", "--nodes", NODES, "--json")
    assert code == 0, err
    row = json.loads(out)
    assert (row["problem"], row["formulation"], row["nodes"]) == ("cartpole", "hs", 21)
    assert row["success"], row["message"]
    assert row["parameters"] == {"pole_length": 0.5}
    assert row["formulation_options"] == {"accelerations": "variables"}  # from the record
    check = row["verification"]  # re-simulated
    assert {"cart_position", "final_state"} <= set(check["max_violation"])
    assert all(np.isfinite(v) for v in check["max_violation"].values())
    assert row["verified"] is True, row["verification_reason"]  # judged by Solution.verify
    code, out, err = run(capsys, "solve", "cartpole", "-f", "hs", "--nodes", NODES, "--pole-length", "0.8")
    assert code == 0, err
    assert "cartpole (pole_length = 0.8 m)" in err
    assert "cost in N^2 s" in out and out.splitlines()[2].split()[:5] == [
        "hs",
        "casadi",
        "ipopt",
        "21",
        "Solve_Succeeded",
    ]


def test_compare_the_registered_example(cartpole, capsys):
    code, out, err = run(capsys, "compare", "cartpole", "--formulations", "tr,cd", "--nodes", COMPARE_NODES, "--json")
    assert code == 0, err
    rows = json.loads(out)
    assert [row["formulation"] for row in rows] == ["tr", "cd"]
    assert all(row["success"] for row in rows), [row["message"] for row in rows]
    costs = [row["cost"] for row in rows]
    assert max(costs) / min(costs) - 1 < 0.2, costs  # one swing-up, two transcriptions
    for row in rows:  # each optimum re-simulated and judged
        assert row["verified"] is True, row["verification_reason"]
        assert row["verification"]["max_violation"]["cart_position"] <= 0.05 * CART_LIMIT


def test_solve_row_takes_the_records_guess_and_options(cartpole):
    row, solution = solve_row(swing_up_problem(), "tr", nodes=11, verify=False)
    assert row["problem"] == "cartpole" and solution.success, row["message"]
    assert solution.formulation_options == {"accelerations": "variables"}
    np.testing.assert_allclose(solution.q[:, -1], [1.0, np.pi], atol=1e-8)  # swung up at x = 1 m


def test_the_example_is_listed_and_its_options_checked(cartpole, capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0 and "cartpole" in out and "--pole-length M" in out
    for argv, fragment in [
        (["solve", "cartpole", "-f", "hs", "--pole-length", "3"], "from 0.2 to 1 m"),
        (["solve", "suspension", "-f", "cd", "--pole-length", "0.5"], "only to problem 'cartpole'"),
    ]:
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == "" and fragment in err, err


def test_a_problem_built_directly_is_recognised(cartpole):
    assert registered_name(swing_up_problem(pole_length=0.7)) == "cartpole"
    assert default_nodes(swing_up_problem()) == 21
    assert example_of(swing_up_problem().replace(name="another")) is None


def test_the_builtin_examples_are_recognised_by_their_problem_names():
    from dynopt_lite.examples.gait import step_problem
    from dynopt_lite.examples.oscillator import isolator_problem

    assert list(EXAMPLES)[:4] == ["suspension", "arm", "gait", "isolator"]
    assert registered_name(step_problem(speed=1.5)) == "gait"
    assert registered_name(isolator_problem(displacement_limit=0.4)) == "isolator"
    for example in EXAMPLES.values():
        assert example.build().name == example.problem_name


def test_registry_rules(cartpole):
    with pytest.raises(ValueError, match="already registered"):
        register(CARTPOLE)
    twin = Example(name="cartpole2", build=swing_up_problem, problem_name="cartpole_swing_up", default_nodes=21)
    with pytest.raises(ValueError, match="already belongs to example 'cartpole'"):
        register(twin)
    with pytest.raises(ValueError, match="default_nodes"):
        Example(name="x", build=swing_up_problem, problem_name="x", default_nodes=2)
    with pytest.raises(ValueError, match="lower <= default <= upper"):
        Parameter("pole_length", "--pole-length", "m", 2.0, 0.2, 1.0)
    assert CARTPOLE.parameter_values({"pole_length": 0.6}) == {"pole_length": 0.6}
    with pytest.raises(ValueError, match="pole_length must be a number from 0.2 to 1 m"):
        CARTPOLE.parameter_values({"pole_length": 5.0})
    with pytest.raises(ValueError, match="unknown parameter.*'mass'.*allowed: pole_length"):
        CARTPOLE.parameter_values({"mass": 1.0})
