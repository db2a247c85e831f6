"""The nested (conventional) formulation refuses what it does not support, before any solve, with a
message that names the formulation and what to use instead: a free final time and first-order states
(lesson 15 shows both messages)."""

from __future__ import annotations

import pytest

import dynopt_lite as dl
from dynopt_lite.examples.arm import lifting_problem
from dynopt_lite.examples.double_integrator import minimum_time_problem
from dynopt_lite.formulations import formulation_entry

ALTERNATIVES = "tr, hs, cd, newmark, hermite, spline"


CASES = {
    "free horizon": (minimum_time_problem, "takes a fixed horizon only"),
    "first-order states": (lambda: lifting_problem(activation=0.04), "does not take first-order states"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_conventional_refuses_with_a_clear_error(case):
    build, reason = CASES[case]
    problem = build()
    with pytest.raises(ValueError) as error:
        dl.solve(problem, "conventional", 21)
    message = str(error.value)
    assert "'conventional'" in message and reason in message
    assert "simultaneous formulation" in message and ALTERNATIVES in message


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_refusal_comes_when_the_transcription_is_made(case):
    """Raised by the formulation's constructor: before an NLP is built, a solver called or a model
    integrated."""
    build, reason = CASES[case]
    with pytest.raises(ValueError, match=reason):
        formulation_entry("conventional")(build(), 21)


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_simultaneous_formulation_takes_the_same_problem(case):
    build, _ = CASES[case]
    problem = build()
    for formulation in ALTERNATIVES.split(", "):
        transcription = formulation_entry(formulation)(problem, 21)
        assert transcription.layout.size > 0
