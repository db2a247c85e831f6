"""Re-solving with a built NLP: new parameter values and bounds give the same optimum as a fresh solve."""

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.models import Oscillator
from dynopt_lite.resolve import Resolver


def test_new_bounds_and_parameters_match_a_fresh_solve():
    base = isolator_problem()
    resolver = Resolver(base, "hs", 61, parameters=["F0"])
    first = resolver.solve()
    assert first.success
    changed = isolator_problem(displacement_limit=0.4).replace(model=Oscillator(force_amplitude=0.8))
    again = resolver.solve(changed)
    fresh = dl.solve(changed, "hs", 61, "casadi")
    assert again.success and fresh.success
    assert abs(again.cost / fresh.cost - 1) < 1e-6
    for name in ("k", "c"):
        assert abs(again.design[name] / fresh.design[name] - 1) < 1e-5
    assert again.stats["build_time_s"] < resolver.build_time
    assert abs(again.verify().peak / again.cost - 1) < 2e-2


def test_parameters_must_be_model_parameters_not_design_variables():
    import pytest

    with pytest.raises(ValueError, match="NLP parameter 'k' must be a model parameter that is not a design"):
        Resolver(isolator_problem(), "tr", 21, parameters=["k"])
