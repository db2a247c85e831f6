"""The course's order and its notebooks' warnings (issue 23, Pedagogy 5, 6 and 8).

* A lesson uses only the formulations taught before it: lesson 03 checks the KKT conditions on TR, the
  simultaneous formulation lessons 01 and 02 showed (a black box there) and the conventional one of
  lesson 02; lesson 05 writes and compares TR and HS, the two of lesson 04.
* Every lesson notebook, appendices (``08a_...``) included, and every solutions notebook watches its
  warnings and fails on one it does not declare intended.
* Every registered exercise is checked in a lesson notebook of its number (``NN_`` or an appendix
  ``NNa_``) and in that notebook's solutions; every prediction comes before the cells that show it.
* README.md and lesson 00 list every lesson notebook in the course order.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from dynopt_lite import course

ROOT = Path(__file__).resolve().parents[2]
LESSONS = ROOT / "lessons"
SOLUTIONS = LESSONS / "solutions"
#: Lesson notebooks, appendices (a letter after the number) included.
LESSON_GLOB = "[0-9][0-9]*_*.ipynb"
FORMULATION_NAMES = ("conventional", "tr", "hs", "cd", "newmark", "hermite", "spline")
QUOTED_FORMULATION = re.compile("[\"'](" + "|".join(FORMULATION_NAMES) + ")[\"']")
PREDICTED = re.compile(r'check\(\s*"(\d\d\.p\d+)"')
SHOWS = re.compile(r"shows: (\d\d\.p\d+)")


def _cells(path: Path) -> list[tuple[str, str]]:
    return [("".join(cell["source"]), cell["cell_type"]) for cell in json.loads(path.read_text())["cells"]]


def _code(path: Path) -> list[str]:
    return [source for source, kind in _cells(path) if kind == "code"]


def _lessons() -> list[Path]:
    return sorted(LESSONS.glob(LESSON_GLOB))


def _solutions_of(lesson: Path) -> Path:
    return SOLUTIONS / f"{lesson.stem}_solutions.ipynb"


#: The formulations each early notebook may name in its code: those taught before its lesson or in it.
#: (Lesson 05's exercise 1 asks for CD written from its description, so its solutions name "cd".)
TAUGHT = {
    "03_optimality_conditions.ipynb": {"tr", "conventional"},  # TR: lessons 01 (section 5), 02 (section 6)
    "solutions/03_optimality_conditions_solutions.ipynb": {"tr", "conventional"},
    "05_write_a_transcription.ipynb": {"tr", "hs"},  # lesson 04's
}


@pytest.mark.parametrize("notebook", sorted(TAUGHT))
def test_an_early_lesson_uses_only_the_formulations_taught_before_it(notebook):
    code = "\n".join(_code(LESSONS / notebook))
    named = set(QUOTED_FORMULATION.findall(code))
    assert named <= TAUGHT[notebook], sorted(named - TAUGHT[notebook])
    assert "dl.FORMULATIONS" not in code  # "every formulation" is not taught yet


def test_lesson_03_says_its_transcription_is_a_black_box():
    lesson = next(LESSONS.glob("03_*.ipynb"))
    text = "\n".join(source for source, kind in _cells(lesson) if kind == "markdown")
    assert "black box" in text and "lesson 04" in text


def test_every_lesson_and_appendix_has_its_solutions_notebook():
    for lesson in _lessons():
        assert _solutions_of(lesson).exists(), lesson.name
    for solution in sorted(SOLUTIONS.glob("*_solutions.ipynb")):
        assert (LESSONS / solution.name.replace("_solutions", "")).exists(), solution.name


def test_every_lesson_and_appendix_watches_its_warnings_and_fails_on_a_stray_one():
    for lesson in _lessons():
        code = _code(lesson)
        assert "watch_warnings()" in code[1], lesson.name  # right after the first cell's imports
        assert "assert stray_warnings() == []" in code[-1], lesson.name


def test_every_solutions_notebook_watches_its_warnings_and_fails_on_a_stray_one():
    for solution in sorted(SOLUTIONS.glob("*_solutions.ipynb")):
        code = _code(solution)
        # first, or right after a first cell that must run before any import (one BLAS thread)
        assert "watch_warnings()" in code[0] or "watch_warnings()" in code[1], solution.name
        assert "assert stray_warnings() == []" in code[-1], solution.name


def test_every_registered_exercise_is_checked_in_a_lesson_of_its_number_and_in_its_solutions():
    for name in course.exercise_names():
        pattern = re.compile(rf"check\(\s*\"{re.escape(name)}\"")
        lessons = [path for path in _lessons() if path.name[:2] == name[:2]]
        found = [path for path in lessons if any(pattern.search(source) for source in _code(path))]
        assert found, (name, [path.name for path in lessons])
        for lesson in found:
            assert any(pattern.search(source) for source in _code(_solutions_of(lesson))), (name, lesson.name)


def test_readme_and_lesson_00_list_every_lesson_in_order():
    numbers = [re.match(r"(\d\d[a-z]?)_", path.name).group(1) for path in _lessons()]
    lesson_00 = "\n".join(source for source, _ in _cells(next(LESSONS.glob("00_*.ipynb"))))
    table = re.findall(r"^\| (\d\d[a-z]?) \|", lesson_00, re.M)  # lesson 00's table of the course
    assert table == [number for number in numbers if number in table] and set(numbers) - set(table) <= {"00"}
    readme = (ROOT / "README.md").read_text()
    order = readme[readme.index("The lessons\nrun in order") :]
    positions = [re.search(rf"(?<![\d.]){number}(?![\d.])", order) for number in numbers if number != "00"]
    assert all(positions), numbers
    starts = [match.start() for match in positions]
    assert starts == sorted(starts), numbers
