"""The harness's typed rows, result object and events: a Row reads back from its JSON bit for bit and
keeps the JSON layout of the command line; compare() returns one Comparison that renders as an HTML
table with units in its header; progress arrives as events; a grid warning raised inside compare()
names the caller's line."""

import dataclasses
import json
import os
import re
import sysconfig
import warnings

import pytest

from dynopt_lite import compare as harness
from dynopt_lite import gridcheck
from dynopt_lite.compare import ROW_KEYS, Comparison, Row, compare
from dynopt_lite.events import RowReused, SolveFinished, SolveStarted
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.examples.suspension import DEFAULT_NODES, suspension_problem
from dynopt_lite.formulations import formulation_entry
from dynopt_lite.report import format_html

#: The keys of a row of a successful solve, in the order of the command line's JSON.
JSON_ORDER = [
    "problem",
    "parameters",
    "formulation",
    "backend",
    "solver",
    "nodes",
    "status",
    "success",
    "cost",
    "design",
    "iterations",
    "wall_time_s",
    "build_time_s",
    "n_variables",
    "n_equality",
    "n_inequality",
    "jac_nnz",
    "message",
    "verification",
    "diagnostics",
    "verified",
    "verification_reason",
]


@pytest.fixture(scope="module")
def isolator_comparison():
    events = []
    result = compare(isolator_problem(), nodes=21, formulations="tr,cd", backends="casadi", progress=events.append)
    return result, events


def test_compare_returns_one_result_with_rows_solutions_and_events(isolator_comparison):
    result, events = isolator_comparison
    assert isinstance(result, Comparison) and len(result) == 2 and result.reused == ()
    assert [row.formulation for row in result] == ["tr", "cd"] and result[0] is result.rows[0]
    assert [solution.formulation for solution in result.solutions] == ["tr", "cd"]
    assert [s.cost for s in result.solutions] == [row.cost for row in result.rows]
    assert [type(event) for event in events] == [SolveStarted, SolveFinished] * 2
    assert [(event.done, event.total) for event in events] == [(0, 2), (1, 2), (1, 2), (2, 2)]
    assert events[1].row is result.rows[0]
    assert str(events[0]) == "[1/2] isolator: tr on casadi (ipopt), 21 nodes ..."
    assert str(events[3]).startswith("[2/2] cd on casadi: Solve_Succeeded, cost ")


def test_row_json_layout_and_round_trip(isolator_comparison):
    result, _ = isolator_comparison
    for row in result.rows:
        document = row.to_json()
        assert list(document) == JSON_ORDER and list(row) == JSON_ORDER and set(ROW_KEYS) <= set(row)
        text = json.dumps(document, allow_nan=False)
        back = Row.from_json(json.loads(text))
        assert back == row and back.to_json() == document and json.dumps(back.to_json(), allow_nan=False) == text
        assert row["cost"] == row.cost and row == document  # a read-only mapping over its JSON
    assert result.to_json() == [row.to_json() for row in result.rows]
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.rows[0].cost = 0.0


def test_error_row_and_extra_entries():
    err = RuntimeError("the solver crashed")
    row = Row.from_error(err, "arm", "tr", "casadi", "ipopt", 11)
    document = row.to_json()
    assert document["status"] == "error" and document["success"] is False and document["cost"] is None
    assert document["message"] == "RuntimeError: the solver crashed"
    assert "final_grip_position" in document and document["final_grip_position"] is None  # the arm's own entry
    assert list(document)[-2:] == ["verified", "verification_reason"]
    assert Row.from_json(document).to_json() == document
    stored = {**document, "status": "Solve_Succeeded", "note": "an entry of an older version"}
    assert Row.from_json(stored)["note"] == "an entry of an older version"  # unknown keys kept, in order
    with pytest.raises(ValueError, match="needs the keys"):
        Row.from_json({"formulation": "tr"})


def test_html_table_marks_the_verdicts_and_does_not_wrap(isolator_comparison):
    result, _ = isolator_comparison
    base = result.rows[0]
    rows = [
        Row.from_json({**base.to_json(), "verified": verdict, "formulation": name})
        for name, verdict in (("tr", True), ("hs", False), ("cd", None))
    ]
    page = format_html(rows, result.limits, result.units)
    cells = re.findall(r"<tr>(.*?)</tr>", page)[1:4]  # the optimum table's rows (after its header)
    verdicts = [re.findall(r"<td style='([^']*)'>([^<]*)</td>", line)[-1] for line in cells]
    assert len({style for style, _ in verdicts}) == 3 and len({text for _, text in verdicts}) == 3
    assert "white-space: nowrap" in page and page.count("<table") == 2
    assert "not verified: hs on casadi" in page


def test_lesson_09_comparison_renders_with_units_in_the_header():
    """The comparison of lesson 09 (the suspension, CasADi, the lesson's fast-mode formulation), on a
    tiny grid: the notebook shows its HTML table, whose header names the units."""
    problem = suspension_problem()
    assert DEFAULT_NODES > 11
    with pytest.warns(UserWarning, match="too coarse"):  # and the verdict says so: not verified
        result = compare(problem, nodes=11, formulations=("cd",), backends="casadi")
    page = result._repr_html_()
    header = re.search(r"<thead>(.*?)</thead>", page).group(1)
    for label in ("cost (m/s^2)", "k1 (N/m)", "c1 (N s/m)", "re-sim peak (m/s^2)", "% of limit"):
        assert label in header, label
    assert "white-space: nowrap" in page
    assert str(result) == harness.format_table(result.rows, result.limits)


def test_grid_warning_inside_compare_names_the_callers_file():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        compare(isolator_problem(), nodes=3, formulations="cd", backends="casadi")
    coarse = [w for w in caught if "too coarse" in str(w.message)]
    assert coarse and all(w.filename == __file__ for w in coarse), [(w.filename, w.lineno) for w in caught]


def test_reused_rows_come_as_events(tmp_path):
    problem = isolator_problem()
    first = compare(problem, nodes=21, formulations="tr", backends="casadi", checkpoint=tmp_path)
    events = []
    again = compare(
        problem, nodes=21, formulations="tr", backends="casadi", checkpoint=tmp_path, progress=events.append
    )
    assert [type(event) for event in events] == [RowReused] and events[0].path == again.reused[0]
    assert again.rows == first.rows and str(events[0]).endswith(again.reused[0].name)
    assert again.solutions[0].cost == first.rows[0].cost


def test_grid_warning_called_back_by_a_library_names_the_packages_line():
    """A check that an installed library calls (a widget's event dispatch, say) names the package's
    outermost line, not the library's."""
    library_file = os.path.join(sysconfig.get_paths()["purelib"], "some_library_dispatch.py")
    dispatch = compile("check(problem, entry, 3)", library_file, "exec")
    scope = {"check": gridcheck.check_resolution, "problem": isolator_problem(), "entry": formulation_entry("cd")}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        exec(dispatch, scope)
    assert [w.filename for w in caught] == [gridcheck.__file__]
