"""The verification problems on the single-DOF damped oscillator.

* :func:`simulation_problem`: the response to F0 sin(omega t) from given initial values; its closed
  form (:func:`dynopt_lite.models.oscillator_exact`) measures every formulation's order of accuracy.
* :func:`isolator_problem`: a small shock-isolator design (the classic dynamic response optimization
  problem): choose stiffness k and damping c to minimize the peak force transmitted to the base,
  max_t |k q + c qd|, subject to a rattle-space limit |q(t)| <= q_max. Soft springs transmit little
  force but move far, so the displacement limit is active and the optimum is interior in k.
  The bounds are chosen so that the stiff corner (k, c at their upper bounds, a second local
  minimum of this nonconvex problem for wider bounds) is excluded.
"""

from __future__ import annotations

from ..models.oscillator import Oscillator
from ..problem import Cost, DesignVariable, PathConstraint, Problem
from .registry import Example

ISOLATOR_HORIZON = 4.0
ISOLATOR_DISPLACEMENT_LIMIT = 0.5


def simulation_problem(horizon: float = 10.0, q0: float = 0.1, v0: float = -0.2, **model_options) -> Problem:
    """Oscillator response from q(0) = q0, qd(0) = v0 over [0, horizon] (no design, no cost)."""
    return Problem(Oscillator(**model_options), horizon, initial_state=([q0], [v0]), name="oscillator_response")


def transmitted_force(response):
    """Force k q + c qd that the spring and damper pass to the base, N."""
    p = response.p
    return p["k"] * response.q[0, :] + p["c"] * response.qd[0, :]


def isolator_problem(
    horizon: float = ISOLATOR_HORIZON, displacement_limit: float = ISOLATOR_DISPLACEMENT_LIMIT, start=(2.0, 0.5)
) -> Problem:
    """Design k (N/m) and c (N s/m) for the least peak transmitted force under |q| <= limit."""
    return Problem(
        Oscillator(),
        horizon,
        design=[DesignVariable("k", 0.1, 10.0, start[0]), DesignVariable("c", 0.05, 2.0, start[1])],
        initial_state=([0.0], [0.0]),
        path_constraints=[PathConstraint("displacement", lambda r: r.q[0, :], -displacement_limit, displacement_limit)],
        cost=Cost(peak=transmitted_force, peak_name="peak_force"),
        name="oscillator_isolator",
    )


def isolator_limits(problem: Problem) -> dict:
    """Limit (m) of the isolator's ``displacement`` group, read back from the problem."""
    group = next(pc for pc in problem.path_constraints if pc.name == "displacement")
    return {"displacement": float(group.upper)}


#: The isolator's record for the harness, the report and the command line (:mod:`.registry`).
EXAMPLE = Example(
    name="isolator",
    build=isolator_problem,
    problem_name="oscillator_isolator",
    default_nodes=101,
    description="the single-DOF shock isolator (k, c for the least peak transmitted force)",
    peak_key="peak_transmitted_force",
    group_limits=isolator_limits,
    cost_unit="N",
    table_unit="N",
    table_note="cost and re-sim peak: the transmitted force, N; design k in N/m, c in N s/m; re-sim: the "
    "optimal design re-simulated with a tight-tolerance integrator",
)
