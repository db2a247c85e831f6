"""The table of bad inputs in docs/bad_inputs.md, row by row.

Each row of the table names a case id, the input, what it gets (an exception type, a warning type
for an input that is accepted with a warning, ``Solution: <status>`` for a solve that fails, or
``exit N`` for a command line run in-process) and a fragment of the message (``...`` stands for text
left out; the pieces must appear in that order). The test reads the table from the doc and runs the case of
each row, so the table and the tests cannot drift apart: a row without a case, or a case without a
row, fails :func:`test_table_and_cases_agree`.
"""

import builtins
import contextlib
import copy
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import dynopt_lite as dl
from dynopt_lite import course, validation
from dynopt_lite.cli import main
from dynopt_lite.compare import compare
from dynopt_lite.datafiles import load_data
from dynopt_lite.examples.oscillator import isolator_problem, simulation_problem
from dynopt_lite.examples.suspension import suspension_problem
from dynopt_lite.feasibility import NEGLIGIBLE_VIOLATION, verdict
from dynopt_lite.models import Oscillator
from dynopt_lite.models.activation import ForceActivation
from dynopt_lite.models.suspension import Suspension
from dynopt_lite.resolve import Resolver
from dynopt_lite.rows import Row
from dynopt_lite.solvers import RawResult

DOC = Path(__file__).resolve().parents[2] / "docs" / "bad_inputs.md"
ROW = re.compile(r"^\| `(?P<id>[a-z0-9-]+)` \| (?P<input>.+?) \| `(?P<gets>[^`]+)` \| `(?P<message>[^`]+)` \|\s*$")


def documented_rows() -> list[dict]:
    rows = []
    for line in DOC.read_text().splitlines():
        if line.startswith("| `"):
            match = ROW.match(line)
            assert match, f"malformed table row in {DOC.name}: {line}"
            rows.append(match.groupdict())
    return rows


# -- the cases ----------------------------------------------------------------------------------
def _suspension_data(path, value) -> dict:
    data = copy.deepcopy(load_data("suspension_5dof"))
    entry = data
    for key in path[:-1]:
        entry = entry[key]
    entry[path[-1]] = value
    return data


def _write_data(folder: Path, data=None, text=None, raw=None) -> Path:
    target = folder / "suspension_5dof.json"
    if raw is not None:
        target.write_bytes(raw)
    else:
        target.write_text(text if text is not None else json.dumps(data))
    return folder


def _oscillator_constraint(size):
    return isolator_problem().replace(
        path_constraints=[dl.PathConstraint("d", lambda r: r.q[0, :], -1.0, 1.0, size=size)]
    )


CASES = {
    # unknown names
    "unknown-formulation": lambda tmp: dl.solve(isolator_problem(), "rk4"),
    "unknown-backend": lambda tmp: dl.solve(isolator_problem(), "tr", backend="matlab"),
    "unknown-solver": lambda tmp: dl.solve(isolator_problem(), "tr", backend="scipy", solver="ipopt"),
    "parameters-of-the-conventional-formulation": lambda tmp: Resolver(
        isolator_problem(), "conventional", 21, parameters=["F0"]
    ),
    "unknown-design-variable": lambda tmp: isolator_problem().replace(
        design=[dl.DesignVariable("spring", 1.0, 2.0, 1.5)]
    ),
    "unknown-model-parameter": lambda tmp: Oscillator().with_parameters(mass=2.0),
    "unknown-override": lambda tmp: suspension_problem(speed=12.0),
    "unknown-initial-guess": lambda tmp: dl.solve(isolator_problem(), "tr", initial_guess="random"),
    "course-prediction-name": lambda tmp: course.reveal("03.1", 1.0),
    "course-intended-warning-pattern": lambda tmp: course.intended_warnings("").__enter__(),
    "course-register-not-an-exercise": lambda tmp: course.register("06.3"),
    "unknown-formulation-option": lambda tmp: dl.solve(
        isolator_problem(), "tr", formulation_options={"accelerations": "implicit"}
    ),
    "unknown-solver-option": lambda tmp: dl.solve(isolator_problem(), "tr", 21, "casadi", no_such_option=1),
    "unknown-ipopt-option": lambda tmp: dl.solve(isolator_problem(), "tr", 21, **{"ipopt.max_itr": 5}),
    "unknown-sqpmethod-option": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqpmethod", max_itr=5),
    "unknown-sqp-option": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", max_itr=5),
    "unknown-sqp-qp-solver": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", qpsol="gurobi9"),
    "sqp-negative-iterations": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", max_iter=-1),
    "sqp-switch-not-a-bool": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", working_set_step="yes"),
    "sqp-on-scipy": lambda tmp: dl.solve(isolator_problem(), "tr", 21, backend="scipy", solver="sqp"),
    "unknown-scipy-option": lambda tmp: dl.solve(isolator_problem(), "tr", 21, "scipy", max_iter=5),
    "unknown-scipy-option-slsqp": lambda tmp: dl.solve(isolator_problem(), "tr", 21, "scipy", "slsqp", tol=1e-9),
    "unknown-formulation-option-key": lambda tmp: dl.solve(
        isolator_problem(), "newmark", 21, formulation_options={"alpha": 0.1}
    ),
    "misspelt-formulation-option-key": lambda tmp: dl.solve(
        isolator_problem(), "tr", 21, formulation_options={"acceleration": "variables"}
    ),
    "solver-option-as-formulation-option": lambda tmp: dl.solve(
        isolator_problem(), "conventional", 11, formulation_options={"maxiter": 3}
    ),
    "unknown-simulation-option": lambda tmp: dl.simulate_formulation(simulation_problem(), "newmark", 21, alpha=0.1),
    "formulation-options-not-a-mapping": lambda tmp: dl.solve(
        isolator_problem(), "tr", formulation_options="variables"
    ),
    # masses and other physical parameters
    "zero-mass": lambda tmp: Oscillator(mass=0.0),
    "negative-mass": lambda tmp: Oscillator(mass=-1.0),
    "negative-mass-in-data": lambda tmp: suspension_problem(
        data=_suspension_data(["parameters", "m2", "value"], -10.0)
    ),
    "zero-inertia": lambda tmp: Suspension().with_parameters(I=0.0),
    "negative-damping": lambda tmp: Oscillator(damping=-0.1),
    # bounds
    "design-lower-above-upper": lambda tmp: dl.DesignVariable("k", 5.0, 1.0, 2.0),
    "constraint-lower-above-upper": lambda tmp: isolator_problem().replace(
        path_constraints=[dl.PathConstraint("displacement", lambda r: r.q[0, :], 1.0, -1.0)]
    ),
    "force-lower-above-upper": lambda tmp: dl.Problem(Oscillator(actuated=True), 1.0, force_bounds=(1.0, -1.0)),
    "start-outside-bounds": lambda tmp: dl.DesignVariable("k", 1.0, 2.0, 3.0),
    # horizon and grid
    "zero-horizon": lambda tmp: isolator_problem(horizon=0.0),
    "negative-horizon": lambda tmp: simulation_problem(horizon=-1.0),
    "too-few-nodes": lambda tmp: dl.solve(isolator_problem(), "tr", nodes=2),
    "too-few-nodes-simulation": lambda tmp: dl.simulate_formulation(simulation_problem(), "cd", nodes=1),
    "non-integer-nodes": lambda tmp: dl.solve(isolator_problem(), "cd", nodes=10.5),
    "grid-exceeds-memory": lambda tmp: dl.solve(suspension_problem(), "tr", nodes=100_000_000),
    "grid-exceeds-memory-transcribe": lambda tmp: dl.transcribe(suspension_problem(), "hs", nodes=100_000_000),
    "grid-too-coarse-for-fastest-mode": lambda tmp: dl.solve(suspension_problem(), "tr", nodes=3),
    # non-uniform grids (issue 22)
    "grid-not-increasing": lambda tmp: dl.solve(isolator_problem(), "tr", nodes=[0.0, 2.0, 1.0, 4.0]),
    "grid-not-starting-at-zero": lambda tmp: dl.solve(isolator_problem(), "hs", nodes=[0.5, 1.0, 2.0, 4.0]),
    "grid-not-ending-at-horizon": lambda tmp: dl.solve(isolator_problem(), "cd", nodes=[0.0, 1.0, 2.0, 3.0]),
    "grid-repeated-times": lambda tmp: dl.solve(isolator_problem(), "hermite", nodes=[0.0, 1.0, 1.0, 4.0]),
    "grid-too-few-times": lambda tmp: dl.solve(isolator_problem(), "spline", nodes=[0.0, 4.0]),
    "grid-nan": lambda tmp: dl.simulate_formulation(simulation_problem(), "newmark", nodes=[0.0, math.nan, 10.0]),
    "mesh-tolerance-zero": lambda tmp: dl.solve(isolator_problem(), "hs", 21, mesh_tolerance=0.0),
    "refine-negative-tolerance": lambda tmp: dl.refine(dl.solve(isolator_problem(), "tr", 11), -1e-6),
    "trajectory-guess-conventional": lambda tmp: dl.solve(
        isolator_problem(), "conventional", 11, initial_guess="interpolation"
    ),
    "non-number-tolerance-simulation": lambda tmp: dl.simulate_formulation(
        simulation_problem(), "tr", 21, tolerance="x"
    ),
    "negative-tolerance-simulation": lambda tmp: dl.simulate_formulation(
        simulation_problem(), "tr", 21, tolerance=-1e-12
    ),
    "negative-max-iterations-simulation": lambda tmp: dl.simulate_formulation(
        simulation_problem(), "tr", 21, max_iterations=-1
    ),
    # checks of a solution or a design by re-simulation
    "zero-samples-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(samples_per_interval=0),
    "non-integer-samples-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(samples_per_interval=2.5),
    "negative-rtol-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(rtol=-1e-10),
    "unknown-window-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(window="open"),
    "non-positive-window-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(window=0.0),
    "non-number-window-verify": lambda tmp: dl.solve(isolator_problem(), "tr", 11).verify(window=[0.1]),
    "nan-solver-cost-check-design": lambda tmp: dl.check_design(isolator_problem(), solver_cost=math.nan),
    "one-sample-check-design": lambda tmp: dl.check_design(isolator_problem(), samples=1),
    "error-estimate-points": lambda tmp: dl.simulate_formulation(simulation_problem(), "tr", 21).error_estimate(
        points=2
    ),
    "wrong-shape-design-check-design": lambda tmp: dl.check_design(isolator_problem(), design=[4.0, 0.4, 1.0]),
    # NaN and infinities
    "nan-parameter": lambda tmp: Oscillator(stiffness=math.nan),
    "infinite-horizon": lambda tmp: simulation_problem(horizon=math.inf),
    "nan-initial-state": lambda tmp: dl.Problem(Oscillator(), 1.0, initial_state=([0.0], [math.nan])),
    "infinite-initial-state": lambda tmp: dl.Problem(Oscillator(), 1.0, initial_state=([math.inf], [0.0])),
    "nan-bound": lambda tmp: dl.DesignVariable("k", math.nan, 2.0, 1.5),
    "infinite-limit": lambda tmp: suspension_problem(seat_travel=math.inf),
    "nan-in-data-file": lambda tmp: suspension_problem(
        directory=_write_data(tmp, _suspension_data(["parameters", "k4", "value"], math.nan))
    ),
    # data files
    "malformed-data-file": lambda tmp: suspension_problem(directory=_write_data(tmp, text='{"parameters": {')),
    "empty-data-file": lambda tmp: load_data("suspension_5dof", _write_data(tmp, text="")),
    "binary-data-file": lambda tmp: load_data("suspension_5dof", _write_data(tmp, raw=b"\xff\xfe\x00{")),
    "missing-data-file": lambda tmp: load_data("suspension_5dof", tmp),
    "misspelt-data-file": lambda tmp: load_data("suspension"),
    "data-file-missing-field": lambda tmp: suspension_problem(
        directory=_write_data(tmp, {k: v for k, v in load_data("suspension_5dof").items() if k != "road"})
    ),
    "data-file-wrong-type": lambda tmp: suspension_problem(
        data=_suspension_data(["parameters", "k4", "value"], "stiff")
    ),
    # shapes and types of the problem's parts
    "not-a-problem": lambda tmp: dl.solve("suspension"),
    "wrong-shape-initial-state": lambda tmp: dl.Problem(Oscillator(), 1.0, initial_state=([0.0, 1.0], [0.0])),
    "initial-state-not-a-pair": lambda tmp: dl.Problem(Oscillator(), 1.0, initial_state=0.0),
    "constraint-size-mismatch": lambda tmp: _oscillator_constraint(2),
    "constraint-size-zero": lambda tmp: _oscillator_constraint(0),
    "constraint-not-a-constraint": lambda tmp: isolator_problem().replace(path_constraints=["displacement"]),
    "path-ends-not-a-bool": lambda tmp: dl.PathConstraint("d", lambda r: r.q[0, :], -1.0, 1.0, ends="no"),
    "actuated-not-a-bool": lambda tmp: Oscillator(actuated="yes"),
    # failed solves: a Solution whose status says why and whose message names the worst groups
    "infeasible-constraints": lambda tmp: dl.solve(isolator_problem(displacement_limit=1e-3), "conventional", 51),
    "infeasible-constraints-simultaneous": lambda tmp: dl.solve(isolator_problem(displacement_limit=1e-3), "hs", 51),
    "iteration-limit-ipopt": lambda tmp: dl.solve(isolator_problem(), "tr", 51, **{"ipopt.max_iter": 2}),
    "iteration-limit-sqpmethod": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqpmethod", max_iter=1),
    "iteration-limit-sqp": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", max_iter=1),
    "time-limit-sqp": lambda tmp: dl.solve(isolator_problem(), "tr", 21, solver="sqp", max_wall_time=1e-9),
    "iteration-limit-scipy": lambda tmp: dl.solve(isolator_problem(), "tr", 51, "scipy", maxiter=3),
    "wall-time-limit-ipopt": lambda tmp: dl.solve(isolator_problem(), "tr", 51, **{"ipopt.max_wall_time": 1e-6}),
    "cpu-time-limit-ipopt": lambda tmp: dl.solve(isolator_problem(), "tr", 51, **{"ipopt.max_cpu_time": 1e-6}),
    "wall-time-limit-scipy": lambda tmp: dl.solve(isolator_problem(), "tr", 51, "scipy", max_wall_time=1e-9),
    "wall-time-limit-conventional-scipy": lambda tmp: dl.solve(
        isolator_problem(), "conventional", 11, "scipy", max_wall_time=1e-9
    ),
    "bad-wall-time-limit-scipy": lambda tmp: dl.solve(isolator_problem(), "tr", 51, "scipy", max_wall_time=-1),
    "bad-blas-threads-scipy": lambda tmp: dl.solve(isolator_problem(), "tr", 21, "scipy", "slsqp", blas_threads=0),
    # stopped by a limit with every group met: the message says so (the cost may not be optimal)
    "iteration-limit-conventional": lambda tmp: dl.solve(
        isolator_problem(), "conventional", 11, **{"ipopt.max_iter": 1}
    ),
    "iteration-limit-conventional-scipy": lambda tmp: dl.solve(
        isolator_problem(), "conventional", 11, "scipy", maxiter=1
    ),
}


def _cli(*argv):
    """``dynopt-lite ARGV`` in-process: (exit status, stdout + stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue() + err.getvalue()


CASES.update(
    {
        # the comparison harness and the command line
        "repeated-formulation-compare": lambda tmp: compare(isolator_problem(), formulations="tr,tr"),
        "progress-not-callable": lambda tmp: compare(isolator_problem(), progress="print"),
        "row-missing-keys": lambda tmp: Row.from_json({"formulation": "tr", "nodes": 11}),
        "row-not-a-mapping": lambda tmp: Row.from_json(["tr", "casadi"]),
        "cli-repeated-formulation": lambda tmp: _cli("compare", "suspension", "--formulations", "tr,tr"),
        "cli-repeated-backend": lambda tmp: _cli("compare", "suspension", "--backends", "casadi,casadi"),
        "cli-unverified-coarse-grid": lambda tmp: _cli("solve", "suspension", "--formulation", "tr", "--nodes", "3"),
        "cli-mesh-tolerance-not-a-number": lambda tmp: _cli(
            "solve", "isolator", "--formulation", "hs", "--mesh-tolerance", "small"
        ),
    }
)


# -- the checks ---------------------------------------------------------------------------------
def assert_pieces_in_order(message: str, documented: str) -> None:
    """Every piece of ``documented`` (split at ``...``) occurs in ``message``, in order."""
    position = 0
    for piece in (p.strip() for p in documented.split("...")):
        if piece:
            found = message.find(piece, position)
            assert found >= 0, f"documented {piece!r} not found (in order) in the message {message!r}"
            position = found + len(piece)


def documented_in(message: str, documented: str) -> bool:
    """Whether :func:`assert_pieces_in_order` holds."""
    try:
        assert_pieces_in_order(message, documented)
    except AssertionError:
        return False
    return True


def test_table_and_cases_agree():
    ids = [row["id"] for row in documented_rows()]
    assert len(ids) == len(set(ids)), "a case id repeats in the table"
    assert set(ids) == set(CASES), (
        f"rows without a case: {sorted(set(ids) - set(CASES))}; cases without a row: {sorted(set(CASES) - set(ids))}"
    )


@pytest.mark.parametrize("row", documented_rows(), ids=lambda row: row["id"])
def test_bad_input(row, tmp_path):
    assert row["id"] in CASES, f"table row {row['id']!r} has no case in {Path(__file__).name}"
    case, gets = CASES[row["id"]], row["gets"]
    if gets.startswith("exit "):
        code, printed = case(tmp_path)
        assert code == int(gets.split()[1]), printed
        assert "Traceback" not in printed
        assert_pieces_in_order(printed, row["message"])
        return
    if gets.startswith("Solution:"):
        solution = case(tmp_path)
        assert isinstance(solution, dl.Solution)
        assert not solution.success
        assert solution.status == gets.split(":", 1)[1].strip()
        assert_pieces_in_order(solution.message, row["message"])
        worst = solution.worst_violations(3)
        if "no constraint group violated" in row["message"]:
            assert all(amount <= NEGLIGIBLE_VIOLATION for _, amount, _ in worst), worst
            return
        assert worst, "a failed solve names its worst-violated constraint groups"
        horizon = solution.problem.horizon
        for _name, amount, time in worst:
            assert amount > 0 and math.isfinite(amount)
            assert time is None or 0.0 <= time <= horizon
        for name in re.findall(r"(\w+) by", row["message"]):
            assert name in [w[0] for w in worst], f"{name} is not among the worst groups {worst}"
        return
    expected = getattr(builtins, gets, None) or getattr(validation, gets)
    if issubclass(expected, Warning):
        with pytest.warns(expected) as record:
            case(tmp_path)
        messages = [str(w.message) for w in record if issubclass(w.category, expected)]
        assert any(documented_in(message, row["message"]) for message in messages), messages
        return
    with pytest.raises(Exception) as excinfo:
        case(tmp_path)
    assert type(excinfo.value) is expected, f"expected {gets}, got {type(excinfo.value).__name__}: {excinfo.value}"
    assert_pieces_in_order(str(excinfo.value), row["message"])


def test_missing_field_error_is_a_value_and_a_key_error(tmp_path):
    """The ValueError every bad input gets, and the KeyError of a missing mapping key."""
    data = {k: v for k, v in load_data("suspension_5dof").items() if k != "road"}
    for caught in (ValueError, KeyError):
        with pytest.raises(caught, match=r"^suspension_5dof data: missing field 'road'$"):
            suspension_problem(directory=_write_data(tmp_path, data))


def test_failure_message_leaves_out_round_off():
    """Round-off amounts (at most NEGLIGIBLE_VIOLATION, SI) are not named as violated groups."""
    raw = RawResult(None, False, "Maximum_Iterations_Exceeded", "Maximum_Iterations_Exceeded", 3)
    amounts = {"initial_state": 4.45e-30, "defect_qd": 0.25, "displacement": 0.0}
    times = {"initial_state": None, "defect_qd": 0.5, "displacement": 0.1}
    success, status, message = verdict(raw, amounts, times, False)
    assert not success and status == "Maximum_Iterations_Exceeded"
    assert message == "Maximum_Iterations_Exceeded; worst violated groups: defect_qd by 0.25 at t = 0.5 s"
    # round-off only, met at the grid: the limit is named instead
    _, _, message = verdict(raw, {"initial_state": 4.45e-30}, {"initial_state": None}, True)
    assert message == (
        "Maximum_Iterations_Exceeded: iteration limit reached; no constraint group violated at "
        "the grid (the cost may not be optimal)"
    )
    # the grid check failed on small SI amounts alone (rows with large scales): they are still named
    raw = RawResult(None, True, "Solve_Succeeded", "Solve_Succeeded", 3)
    success, status, message = verdict(raw, {"defect_qd": 5e-10}, {"defect_qd": 0.5}, False)
    assert (success, status) == (False, "infeasible_at_grid")
    assert "worst violated groups: defect_qd by 5e-10 at t = 0.5 s" in message


CASES.update(
    {
        # the parameter studies (dynopt_lite.studies): the grid is refused before any worker starts
        "cli-sweep-unknown-parameter": lambda tmp: _cli("sweep", "isolator", "--param", "stiffness=1:2:3"),
        "cli-sweep-bad-range": lambda tmp: _cli("sweep", "isolator", "--param", "displacement_limit=0.4:0.5"),
        "cli-sweep-count-below-one": lambda tmp: _cli("sweep", "isolator", "--param", "displacement_limit=0.4:0.5:0"),
        "cli-sweep-unknown-problem": lambda tmp: _cli("sweep", "nosuch", "--param", "speed=1:2:3"),
        "cli-sweep-out-of-range": lambda tmp: _cli("sweep", "gait", "--param", "speed=0.1:1:3"),
        "cli-sweep-unknown-continuation": lambda tmp: _cli(
            "sweep", "isolator", "--param", "displacement_limit=0.4:0.5:2", "--continuation", "speed"
        ),
    }
)


def _activated_oscillator_problem():
    """The oscillator with first-order force activation and a design variable (for the nested formulation)."""
    model = ForceActivation(Oscillator(actuated=True))
    return dl.Problem(
        model,
        1.0,
        design=[dl.DesignVariable("k", 1.0, 8.0, 4.0)],
        initial_state=([0.0], [0.0], [0.0]),
        cost=dl.Cost(integral=lambda r: r.q[0, :] ** 2),
    )


CASES.update(
    {
        # first-order states (dynopt_lite.formulations.first_order)
        "first-order-state-without-initial-value": lambda tmp: dl.Problem(
            ForceActivation(Oscillator(actuated=True)), 1.0, initial_state=([0.0], [0.0])
        ),
        "first-order-state-missing-in-mapping": lambda tmp: dl.Problem(
            ForceActivation(Oscillator(actuated=True)), 1.0, initial_state=([0.0], [0.0], {})
        ),
        "state-bounds-without-first-order-states": lambda tmp: dl.Problem(
            Oscillator(), 1.0, state_bounds=([0.0], [1.0])
        ),
        "first-order-states-in-conventional": lambda tmp: dl.solve(_activated_oscillator_problem(), "conventional", 11),
    }
)


def _refinement_panel(start):
    from dynopt_lite.widgets.refinement import refinement_panel

    return refinement_panel(start)


class _TabulatedLoad(Oscillator):
    """The oscillator with a load looked up in a table of times (np.interp on t)."""

    name = "tabulated_load"

    def residual(self, t, q, qd, qdd, u, p):
        return super().residual(t, q, qd, qdd, u, p) - np.interp(t, [0.0, 0.5, 1.0], [0.0, 1.0, 0.0])


def _free_horizon_design_problem():
    """The oscillator with a free horizon and a design variable (for the nested formulation)."""
    return dl.Problem(
        Oscillator(),
        dl.FreeHorizon(0.5, 2.0),
        design=[dl.DesignVariable("k", 1.0, 8.0, 4.0)],
        initial_state=([0.0], [0.0]),
        cost=dl.Cost(time=1.0, integral=lambda r: r.q[0, :] ** 2),
    )


CASES.update(
    {
        # the nested formulation with forces as design (its control grid) and its degrees of freedom
        "control-grid-of-one-point": lambda tmp: dl.solve(
            isolator_problem().replace(model=Oscillator(actuated=True)),
            "conventional",
            11,
            formulation_options={"control_points": 1},
        ),
        "overconstrained-conventional": lambda tmp: dl.solve(
            isolator_problem().replace(design=isolator_problem().design[:1], cost=None, final_state=([0.0], [0.0])),
            "conventional",
            11,
        ),
        # the refinement panel of lesson 14 (dynopt_lite.widgets.refinement)
        "refinement-panel-not-a-solution": lambda tmp: _refinement_panel("tr"),
        # free final time (dynopt_lite.problem.FreeHorizon)
        "horizon-bounds-reversed": lambda tmp: dl.Problem(Oscillator(), dl.FreeHorizon(2.0, 1.0)),
        "horizon-bound-non-positive": lambda tmp: dl.Problem(Oscillator(), (0.0, 1.0, 2.0)),
        "horizon-start-outside-bounds": lambda tmp: dl.Problem(Oscillator(), (1.0, 3.0, 2.0)),
        "horizon-pair": lambda tmp: dl.Problem(Oscillator(), (1.0, 2.0)),
        "free-horizon-tabulated-forces": lambda tmp: dl.Problem(_TabulatedLoad(), dl.FreeHorizon(0.5, 2.0)),
        "free-horizon-in-conventional": lambda tmp: dl.solve(_free_horizon_design_problem(), "conventional", 11),
    }
)
