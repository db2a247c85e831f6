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


def test_the_library_sqp_resolves_with_new_bounds_and_parameters():
    """The SQP's compiled functions are built once; a rebound NLP gives them new numbers, and the
    warm start from the last optimum (with its multipliers) takes fewer iterations than the cold one."""
    resolver = Resolver(isolator_problem(), "hs", 61, parameters=["F0"], solver="sqp")
    first = resolver.solve()
    assert first.success and first.status == "converged"
    changed = isolator_problem(displacement_limit=0.4).replace(model=Oscillator(force_amplitude=0.8))
    again = resolver.solve(changed)
    fresh = dl.solve(changed, "hs", 61, "casadi", solver="sqp")
    ipopt = dl.solve(changed, "hs", 61, "casadi")
    assert again.success and fresh.success
    assert abs(again.cost / fresh.cost - 1) < 1e-6 and abs(again.cost / ipopt.cost - 1) < 1e-6
    assert again.multipliers["displacement"].max() > 0  # the tighter limit is active and priced
    assert again.stats["iterations"] < fresh.stats["iterations"]


def test_a_rebound_nlp_of_another_structure_is_refused_by_the_sqp():
    import pytest

    resolver = Resolver(isolator_problem(), "tr", 21, solver="sqp")
    from dynopt_lite.guesses import trajectory_source

    transcription = dl.formulations.get_formulation("tr")(isolator_problem(), 31)
    other = dl.nlp.NLP(transcription, transcription.initial_guess(*trajectory_source(isolator_problem(), "simulation")))
    with pytest.raises(ValueError, match="variables and equality rows of the one it was built for"):
        resolver.built.run(other.to_scaled(other.z0), nlp=other)


def test_parameters_must_be_model_parameters_not_design_variables():
    import pytest

    with pytest.raises(ValueError, match="NLP parameter 'k' must be a model parameter that is not a design"):
        Resolver(isolator_problem(), "tr", 21, parameters=["k"])
