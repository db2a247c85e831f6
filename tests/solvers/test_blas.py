"""The BLAS threads solvers run with (dynopt_lite.solvers.blas)."""

import numpy as np
from threadpoolctl import threadpool_info

import dynopt_lite as dl
from dynopt_lite.examples.oscillator import isolator_problem
from dynopt_lite.solvers.blas import _casadi_openblas, blas_threads


def test_casadi_openblas_runs_one_thread_once_the_backend_is_imported():
    library = _casadi_openblas()
    assert library is None or library.openblas_get_num_threads() == 1


def test_the_limit_applies_inside_the_block_and_is_restored_after():
    before = [entry["num_threads"] for entry in threadpool_info() if entry["user_api"] == "blas"]
    with blas_threads(1):
        assert all(entry["num_threads"] == 1 for entry in threadpool_info() if entry["user_api"] == "blas")
    assert [entry["num_threads"] for entry in threadpool_info() if entry["user_api"] == "blas"] == before


def test_slsqp_gives_the_same_optimum_with_and_without_the_limit():
    limited = dl.solve(isolator_problem(), "tr", 31, "scipy", "slsqp")
    free = dl.solve(isolator_problem(), "tr", 31, "scipy", "slsqp", blas_threads=None)
    assert limited.success and free.success
    np.testing.assert_allclose(limited.design_vector, free.design_vector, rtol=1e-8)
