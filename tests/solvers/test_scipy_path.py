"""The SciPy path (trust-constr) on the two cases that used to stall, through the command line's settings.

- Spline on the suspension at 401 points: the library's augmented-system factorization needs its
  pivoted fallback on some late Jacobians (without it, more than a thousand iterations);
- the gait step (hs, 81 points): converges once the foot-clearance rows at t = 0 and T, dependent on
  periodicity and landing, are left out (``PathConstraint(ends=False)``).

Both must converge to IPOPT's optimum. The iteration limits are several times the measured counts
(benchmarks/README.md) and far below those of the stalled runs.
"""

import pytest

from dynopt_lite.compare import solve_row
from dynopt_lite.solvers import augmented_system


def _pair(problem, formulation, nodes, maxiter, monkeypatch):
    made = []
    original = augmented_system.Projections.__init__

    def init(self):
        original(self)
        made.append(self)

    monkeypatch.setattr(augmented_system.Projections, "__init__", init)
    _, ipopt = solve_row(problem, formulation, "casadi", nodes, verify=False)
    _, trust = solve_row(problem, formulation, "scipy", nodes, options={"maxiter": maxiter}, verify=False)
    return ipopt, trust, made


@pytest.mark.slow
def test_spline_at_401_points_converges_with_the_pivoted_fallback(monkeypatch):
    ipopt, trust, made = _pair("suspension", "spline", 401, 300, monkeypatch)
    assert ipopt.success and trust.success, trust.message
    assert trust.stats["iterations"] < 300
    assert abs(trust.cost / ipopt.cost - 1) < 1e-4
    assert sum(p.counts["pivoted_factorizations"] for p in made) > 0  # the fallback was used


@pytest.mark.slow
def test_gait_converges_with_trust_constr(monkeypatch):
    ipopt, trust, _ = _pair("gait", "hs", None, 400, monkeypatch)
    assert ipopt.success and trust.success, trust.message
    assert trust.stats["iterations"] < 400
    assert abs(trust.cost / ipopt.cost - 1) < 1e-3
