"""dynopt_lite.stability: the one-step amplification and the step limits of the formulations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynopt_lite.stability import amplification, is_stable, step_limit

COARSE = np.arange(0.25, 5.0, 0.25)


@pytest.mark.parametrize("formulation, limit", [("cd", 2.0), ("hermite", 3.0), ("spline", 2 * math.sqrt(3))])
def test_conditional_limits_are_the_classical_ones(formulation, limit):
    assert step_limit(formulation, samples=COARSE, tolerance=1e-5) == pytest.approx(limit, abs=2e-5)


@pytest.mark.parametrize("formulation", ["tr", "hs", "newmark"])
def test_unconditionally_stable_formulations_have_no_limit(formulation):
    assert math.isinf(step_limit(formulation, samples=(0.5, 2.5, 10.0, 100.0)))
    assert amplification(formulation, 50.0) == pytest.approx(1.0, abs=1e-9)


def test_the_conventional_formulation_has_newmarks_limit_and_unstable_means_growth():
    assert math.isinf(step_limit("conventional", samples=(1.0, 10.0)))
    assert not is_stable("cd", 2.5) and amplification("cd", 2.5) > 1.5


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_bad_omega_h_is_a_value_error(bad):
    with pytest.raises(ValueError, match="omega_h"):
        amplification("cd", bad)


def test_bad_samples_are_a_value_error():
    with pytest.raises(ValueError, match="samples"):
        step_limit("cd", samples=(2.0, 1.0))
