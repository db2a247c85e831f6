"""dynopt_lite.course.check: right and wrong answers, hints that do not reveal the answer, bad names.

The exercises used here have cheap references (counts and a static computation); the solution
notebooks check every exercise's worked answer against its reference when nbval runs them.
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynopt_lite import course

ROOT = Path(__file__).resolve().parents[2]
CHEAP = ("03.1", "04.3", "05.1", "05.3", "06.3", "09.1", "09.2")


def _spellings(value):
    """Ways a reference could be printed inside a message."""
    leaves = [value] if np.isscalar(value) else list(np.ravel(np.asarray(value, dtype=object)))
    texts = []
    for leaf in leaves:
        if isinstance(leaf, str):
            texts.append(leaf)
        else:
            texts += [str(leaf), f"{float(leaf):.3g}", f"{float(leaf):.4g}", f"{float(leaf):.6g}"]
    return texts


@pytest.mark.parametrize("name", CHEAP)
def test_the_reference_answer_is_right(name):
    result = course.check(name, course.reference_answer(name))
    assert result.correct and bool(result)
    assert "right" in result.message and name in result.message


@pytest.mark.parametrize("name", CHEAP)
def test_a_wrong_answer_is_wrong_with_a_hint_and_no_answer(name):
    reference = course.reference_answer(name)
    if isinstance(reference, str):
        wrong = "hermite" if reference != "hermite" else "tr"
    else:
        wrong = tuple(1.5 * np.ravel(reference) + 1) if np.ndim(reference) else 1.5 * reference + 1
    result = course.check(name, wrong)
    assert not result.correct and not bool(result)
    assert "Hint:" in result.message and course.REGISTRY.lookup(name).hint in result.message
    for text in _spellings(reference):
        if isinstance(reference, str) or len(text) > 1:
            assert text not in result.message.replace(name, ""), (name, text)


def test_tolerances_decide():
    reference = course.reference_answer("09.2")  # rtol 1e-4
    assert course.check("09.2", reference * (1 + 5e-5))
    assert not course.check("09.2", reference * (1 + 5e-4))


def test_an_answer_of_the_wrong_shape_is_wrong_and_says_what_is_asked():
    result = course.check("09.1", 0.01)  # three sags asked, one given
    assert not result.correct
    assert course.describe("09.1") in result.message


def test_non_numbers_and_non_finite_answers_are_wrong():
    assert not course.check("04.3", "many")
    assert not course.check("04.3", float("nan"))
    assert not course.check("06.3", 3)


def test_an_unknown_exercise_is_a_value_error_listing_the_names():
    with pytest.raises(ValueError) as error:
        course.check("99.9", 1.0)
    message = str(error.value)
    assert "99.9" in message
    for name in course.exercise_names():
        assert name in message


def test_the_checker_knows_no_lesson_and_importing_the_course_loads_none():
    # dependencies in one direction: lesson_NN -> checker; the registry reads a lesson on first use
    checker = ast.parse((ROOT / "dynopt_lite" / "course" / "checker.py").read_text())
    imported = [node for node in ast.walk(checker) if isinstance(node, (ast.Import, ast.ImportFrom))]
    assert imported and not [ast.unparse(n) for n in imported if isinstance(n, ast.ImportFrom) and n.level]
    assert not [ast.unparse(n) for n in imported if "dynopt_lite" in ast.unparse(n)]
    code = (
        "import sys, dynopt_lite.course as c; "
        "assert not [m for m in sys.modules if m.startswith('dynopt_lite.course.lesson_')]; "
        "c.describe('04.3'); "
        "assert [m for m in sys.modules if m.startswith('dynopt_lite.course.lesson_')] == "
        "['dynopt_lite.course.lesson_04']"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_every_lesson_module_imports_at_the_top_only():
    for path in sorted((ROOT / "dynopt_lite" / "course").glob("*.py")):
        nested = [
            node
            for function in ast.walk(ast.parse(path.read_text()))
            if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef))
            for node in ast.walk(function)
            if isinstance(node, (ast.Import, ast.ImportFrom))
        ]
        assert not nested, (path.name, [ast.unparse(node) for node in nested])
        assert len(path.read_text().splitlines()) < 400, path.name


def test_registering_twice_or_a_bad_name_is_a_value_error():
    with pytest.raises(ValueError, match="registered twice"):
        course.register(course.exercise("06.3", "x", "y")(lambda: 0))
    with pytest.raises(ValueError, match="NN.k"):
        course.exercise("four", "x", "y")
    with pytest.raises(ValueError, match="rtol"):
        course.exercise("98.1", "x", "y", rtol=-1.0)


def test_every_exercise_has_a_hint_and_a_lesson():
    lessons = {path.name[:2] for path in (ROOT / "lessons").glob("[0-9][0-9]_*.ipynb")}
    for name in course.exercise_names():
        entry = course.REGISTRY.lookup(name)
        assert entry.hint and entry.asks, name
        assert name.split(".")[0] in lessons, name


def _sources(path):
    return [("".join(cell["source"]), cell["cell_type"]) for cell in json.loads(path.read_text())["cells"]]


def test_every_lesson_with_exercises_registers_them():
    for lesson in sorted((ROOT / "lessons").glob("[0-9][0-9]*_*.ipynb")):
        if any(kind == "markdown" and "## Exercises" in source for source, kind in _sources(lesson)):
            assert any(name.startswith(lesson.name[:2] + ".") for name in course.exercise_names()), lesson.name


def test_a_self_check_of_lesson_05_agrees_with_the_closed_form():
    # 05.3: TR's position-defect multipliers approximate the constant costate p_x of the double integrator
    from dynopt_lite.examples.double_integrator import exact_solution

    p_x = exact_solution(0.0)["p_x"]
    assert abs(course.reference_answer("05.3") / p_x - 1) < 2e-2
    assert course.reference_answer("05.1") < exact_solution(0.0)["J"]  # CD's trapezoid cost lies below J*


def test_the_suspension_animation_shows_both_designs_with_a_labelled_factor():
    from matplotlib.animation import FuncAnimation

    from dynopt_lite.examples.suspension import starting_design, suspension_problem
    from dynopt_lite.plotting import animate_suspension

    problem = suspension_problem(horizon=0.5)
    design = np.array([starting_design(problem)[name] for name in problem.design_names])
    animation = animate_suspension(
        problem, {"start": design, "stiffer": 1.2 * design}, frames=3, exaggeration=4.0, dpi=30
    )
    assert isinstance(animation, FuncAnimation)
    figure = animation._fig
    assert "exaggerated 4 times" in figure._suptitle.get_text()
    assert len(figure.axes) == 3  # two scenes and the acceleration plot
    assert "<script" in animation.to_jshtml()
    with pytest.raises(ValueError, match="exaggeration"):
        animate_suspension(problem, {"start": design}, exaggeration=0.0)
    with pytest.raises(ValueError, match="designs"):
        animate_suspension(problem, {})


PREDICTED = re.compile(r'check\(\s*"(\d\d\.p\d+)"')
SHOWS = re.compile(r"shows: (\d\d\.p\d+)")


def prediction_order_errors(cells):
    """What is wrong with the predictions of one notebook's (source, kind) cells, as messages.

    A prediction ``check("NN.pk", ...)`` must come before every cell marked ``shows: NN.pk``; at least
    one marked cell must reveal it (``reveal("NN.pk", ...)``); a marker must name a prediction.
    """
    predicted = {
        name: i for i, (source, kind) in enumerate(cells) if kind == "code" for name in PREDICTED.findall(source)
    }
    shown = {}
    for i, (source, _) in enumerate(cells):
        for name in SHOWS.findall(source):
            shown.setdefault(name, []).append(i)
    errors = [f"{name}: marked as shown but never predicted" for name in shown if name not in predicted]
    for name, i in predicted.items():
        if not shown.get(name):
            errors.append(f"{name}: no cell shows its answer")
        elif i > min(shown[name]):
            errors.append(f"{name}: predicted in cell {i}, after cell {min(shown[name])} shows its answer")
        elif not any(f'reveal("{name}"' in cells[j][0] for j in shown[name]):
            errors.append(f"{name}: never revealed")
    return errors


#: Lessons that ask no recorded prediction yet: lesson 12 asks its predictions through exercises 12.1
#: and 12.3, whose checks compare them with the library's counts.
WITHOUT_PREDICTIONS = {"12"}


def test_every_prediction_comes_before_every_cell_that_shows_its_answer():
    # lessons and their appendices (08a): tests/course/test_course_order.py checks the appendices' own rules
    for lesson in sorted((ROOT / "lessons").glob("[0-9][0-9]*_*.ipynb")):
        cells = _sources(lesson)
        assert prediction_order_errors(cells) == [], lesson.name
        names = {name for source, kind in cells if kind == "code" for name in PREDICTED.findall(source)}
        assert all(name[:2] == lesson.name[:2] for name in names), lesson.name
        assert names or lesson.name[:2] in WITHOUT_PREDICTIONS, f"{lesson.name} records no prediction"


def test_the_order_test_catches_a_prediction_after_its_answer():
    good = [('check("07.p1", ...)', "code"), ('# shows: 07.p1\nreveal("07.p1", 1)', "code")]
    assert prediction_order_errors(good) == []
    late = [("<!-- shows: 07.p1 --> CD is stable below 2", "markdown"), *good]
    assert prediction_order_errors(late) == ["07.p1: predicted in cell 1, after cell 0 shows its answer"]
    assert prediction_order_errors([good[0]]) == ["07.p1: no cell shows its answer"]


def test_a_prediction_is_recorded_then_revealed_beside_the_measurement():
    assert "replace ..." in course.check("99.p1", ...).message
    assert "99.p1" not in course.PREDICTIONS.recorded
    assert "recorded" in course.check("99.p1", 0.5).message
    assert "you predicted 0.5; measured 0.44" in repr(course.reveal("99.p1", 0.44))
    assert "no prediction recorded" in repr(course.reveal("99.p2", 1.0))
    with pytest.raises(ValueError, match="NN.pk"):
        course.reveal("99.1", 1.0)


def test_a_stray_warning_is_recorded_and_an_intended_one_is_not():
    import warnings

    from dynopt_lite.course.warnings_watch import WarningWatch

    watch = WarningWatch()
    original = warnings.showwarning
    try:
        warnings.showwarning = lambda *args, **kwargs: None  # the watch shows through this: silent here
        watch.install()
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            with watch.expect("too coarse"):
                warnings.warn("nodes = 3 is too coarse for the fastest mode", UserWarning, stacklevel=1)
            warnings.warn("something else", UserWarning, stacklevel=1)
    finally:
        warnings.showwarning = original
    assert watch.intended == ["UserWarning: nodes = 3 is too coarse for the fastest mode"]
    assert watch.stray == ["UserWarning: something else"]
    with pytest.raises(ValueError, match="regular expression"):
        with watch.expect(""):
            pass


FUNCTION_EXERCISES = ("02.3", "02.4", "03.4", "04.4", "06.4", "11.4", "14.1", "14.2", "15.1", "15.2")


def test_at_least_six_exercises_check_a_students_function_and_all_are_tested_below():
    written = [name for name in course.exercise_names() if course.REGISTRY.lookup(name).inputs is not None]
    assert sorted(written) == sorted(FUNCTION_EXERCISES) and len(written) >= 6


@pytest.mark.parametrize("name", FUNCTION_EXERCISES)
def test_a_function_exercise_checks_the_students_function_not_a_library_result(name):
    entry = course.REGISTRY.lookup(name)
    library = course.reference_answer(name)
    assert entry.inputs is not None and callable(library)
    assert course.check(name, library)  # a function that computes the library's rows is right
    arguments = entry.inputs(np.random.default_rng(0))
    result = library(*arguments)  # a library call's result, in place of the function
    assert not course.check(name, result)
    assert not course.check(name, lambda *args: result)  # right at one point, wrong at random others
    assert not course.check(name, lambda *args: 2 * library(*args))
    assert "raised" in course.check(name, lambda *args: 1 / 0).message


@pytest.mark.parametrize("name", ("03.3", "06.3"))
def test_a_multi_part_answer_wrong_in_any_one_part_is_wrong(name):
    # every part is checked: the reference with a single entry changed is refused, whichever entry
    reference = course.reference_answer(name)
    leaves = len(course.checker.flatten(reference))
    assert leaves >= 4 and not isinstance(reference, str)
    for index in range(leaves):
        flat = np.array([value for _, value in course.checker.flatten(reference)], dtype=float)
        flat[index] = 2 * flat[index] + 1
        if isinstance(reference, dict):
            rows = iter(flat)
            answer = {key: tuple(next(rows) for _ in values) for key, values in sorted(reference.items())}
        else:
            answer = tuple(flat)
        assert not course.check(name, answer), (name, index)
    assert course.check(name, reference)
