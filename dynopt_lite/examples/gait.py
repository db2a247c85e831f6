"""One periodic step of the planar five-link walker (benchmark ``gait_5link``).

Benchmark definition: ``docs/gait_5link.md``; the model is
:class:`dynopt_lite.models.gait.Gait` (absolute link angles, stance foot pinned at the origin).
With step length S and speed V, T = S / V::

    find      q(t), tau(t) on [0, T]                          (no design variables, no initial state)
    minimize  J = integral_0^T sum_j tau_j^2 dt                N^2 m^2 s                 [cost]
    subject   M(q) qdd + h(q, qd) = B tau                      single stance (the model)
              (q(0), qd(0)) = heel_strike(q(T), qd(T))         periodic through the impact  [periodicity]
              swing foot(T) = (S, 0)                            heel strike at S              [landing]
              y_swing(t_j) >= 0, 0 < t_j < T                    foot above ground             [foot_clearance]
              0 <= knee flexion(t_j) <= pi (both knees)        no hyperextension             [knee_flexion]
              |tau| <= 150 N m (stance ankle), 250 N m (knees, hips)   simple bounds on the forces

The initial swing-foot position is *not* constrained: with periodicity, the trailing foot at t = 0 is
the old stance foot, at (-S, 0) relative to the new one, automatically (the relabelling makes
y_swing(0) = -y_swing(T)); constraining it too makes the constraint Jacobian rank-deficient.

Admissibility (:func:`admissibility`) is checked on every optimum: stance vertical force >= 0,
|Fx / Fy| <= mu = 0.8 for the stance force and for the heel-strike impulse, impulse pointing up,
swing foot arriving with downward velocity, trailing foot leaving with upward velocity >= 0.
``step_problem(admissibility_constraints=True)`` imposes them as constraints (groups
``stance_force``, ``impulse_friction``, ``impulse_up``, ``foot_arrival``, ``trailing_takeoff``).

The foot-clearance rows at t = 0 and T would be implied by periodicity and landing (y(0) = -y(T) = 0),
active and linearly dependent on those rows (a rank-deficient constraint Jacobian): the group is
imposed at the interior grid points only (``PathConstraint(..., ends=False)``).

Initial guess and local optima
------------------------------
The API's "interpolation" guess is a straight line between given end states, which this problem
lacks (it becomes q = 0, qd = 0 throughout); from it IPOPT converges to a costlier local optimum
whose stance force leaves the friction cone, and with the admissibility constraints to one that
leaves it between the grid points (benchmarks/README.md, "Gait", has the costs). From the
walking-like :func:`initial_guess` (double-support end configurations, a swing-knee bump for
clearance, inverse-dynamics torques) every formulation reaches the admissible optimum J = 1210.8
(HS, 321 nodes), in which the swing foot skims the ground (y = 0 at several grid points) during
the last quarter of the step. Pass :func:`initial_guess` as ``initial_guess=`` (a callable
t -> (q, qd, qdd, u)); wrapped as a Solution it would get the warm-start barrier
``ipopt.mu_init = 1e-4``, from which IPOPT ends at that inadmissible optimum too.

Verification
------------
:func:`resimulation_check` re-simulates the step open loop. The walker is unstable (the error of the
re-simulation grows fast late in the step), so the landing error depends on the accuracy of the
torque interpolant far more than the cost does: within 2 cm at the default grid only for the
fourth-order trajectories (HS, Hermite), for the second-order ones on far finer grids
(benchmarks/README.md, "Gait", has the grids). The verdict of a row (:meth:`Solution.verify`)
re-simulates in windows instead, started from the grid states and sized from the walker's largest
growth rate along the step (about 58 1/s with the torques held fixed: windows of about 0.035 s),
which judges the transcription rather than the instability.
"""

from __future__ import annotations

import math

import numpy as np

from .. import xp
from ..models.gait import Gait
from ..problem import BoundaryCondition, Cost, FreeHorizon, PathConstraint, Problem, Response
from ..results import Solution
from .registry import Example, Parameter

#: Step length S (m) and walking speed V (m/s) of the benchmark (T = S / V = 0.5 s).
STEP_LENGTH = 0.6
SPEED = 1.2
#: Bounds of a free step length, m (``step_problem(step_length="free")``): the swing foot lands between
#: half and one and a third of the benchmark's step.
FREE_STEP_BOUNDS = (0.3, 0.8)
#: Default grid of the command line and :mod:`dynopt_lite.compare` (that of ``tests/examples/test_gait_task.py``
#: and lesson 11): every formulation within 1 % of the converged cost, HS and Hermite re-simulated
#: within 2 cm of the step length (benchmarks/README.md, "Gait", has the values).
DEFAULT_NODES = 81
#: Converged effort J* of the default step (:data:`STEP_LENGTH`, :data:`SPEED`), N^2 m^2 s: HS at 161 and
#: 321 nodes (the grid study of ``tests/examples/test_gait_task.py``).
EFFORT_REFERENCE = 1210.835
#: How well J* is known, N^2 m^2 s (half the difference of the 161- and 321-node values, rounded up).
EFFORT_REFERENCE_UNCERTAINTY = 0.002
#: Formulation options of the command line and the harness (as in the tests): TR and HS with the
#: accelerations as variables.
FORMULATION_OPTIONS = {"tr": {"accelerations": "variables"}, "hs": {"accelerations": "variables"}}
#: IPOPT options of the command line and the harness: IPOPT's own bound relaxation (1e-8, IPOPT's
#: default) in place of the solver class's ``ipopt.bound_relax_factor = 0``
#: (:data:`dynopt_lite.solvers.SOLVER_OPTIONS`). With the foot-clearance rows at t = 0 and T left out
#: (see above), the bounds as given reach the same optimum in as many iterations; with those dependent
#: rows they do not (benchmarks/README.md, "Gait", measures both).
SOLVER_OPTIONS = {"ipopt": {"ipopt.bound_relax_factor": 1e-8}}
#: Iteration caps of the nested formulation on the walker: single shooting from the guess does not
#: reach the step's optimum (lesson 12 shows why: the open-loop recursion amplifies errors over the
#: step), and each iteration integrates the whole step, so `compare gait` caps its
#: attempt and reports the point it reached instead of running for many minutes.
CONVENTIONAL_SOLVER_OPTIONS = {"ipopt": {"ipopt.max_iter": 100}, "slsqp": {"maxiter": 100}}
#: Swing-knee flexion bump of :func:`guess_trajectory`, rad. The step problem has several local optima
#: (module docstring); this start leads every formulation to the admissible one on the grids of the
#: tests and lessons (21 to 81 nodes; benchmarks/README.md, "Gait", lists the grids and speeds checked).
CLEARANCE_KNEE = 1.0
#: Knee flexion rows of the joint angles (stance knee, swing knee).
KNEE_ROWS = (1, 4)
#: Upper bound of knee flexion, rad. Absolute angles are not wrapped: flexion above pi means the shank
#: has swung through the folded position and lies in front of the thigh line again, which is the
#: hyperextension the benchmark forbids ("the shank does not pass the thigh line forward"). Without
#: it IPOPT finds steps whose swing shank turns almost a full revolution (benchmarks/README.md, "Gait").
MAX_KNEE_FLEXION = np.pi
#: Slack of every admissibility check, in the check's SI unit (N, 1, N s, m/s): the NLP's feasibility
#: tolerance, so that a condition imposed as a constraint and active at the optimum passes.
ADMISSIBILITY_TOLERANCE = 1e-6
#: Names of the admissibility checks (keys of :func:`admissibility`'s ``checks``).
ADMISSIBILITY_CHECKS = (
    "stance_vertical_force",
    "stance_friction",
    "impulse_up",
    "impulse_friction",
    "foot_arrival_downward",
    "trailing_foot_takeoff",
)


def _column(v):
    """A flat state vector (NumPy (n,) or CasADi (n, 1)) as a one-point block (n, 1)."""
    return v if xp.is_symbolic(v) else np.reshape(np.asarray(v), (-1, 1))


def torque_effort(response: Response):
    """Sum of the five squared joint torques at every time point, N^2 m^2 (the integrand of the cost)."""
    u = response.u
    return sum(u[j, :] ** 2 for j in range(5))


def _effort_per_benchmark_step(speed: float):
    """The integrand of a free step's cost: the torque effort per distance walked, times the
    benchmark's step, (S_0 / S) sum tau_i^2 with S = V T (T from the parameter mapping's ``"horizon"``):
    at S = S_0 it is the fixed step's cost, so the two compare like for like."""

    def integrand(response: Response):
        return torque_effort(response) * (STEP_LENGTH / speed) / response.p["horizon"]

    return integrand


def _periodicity(model: Gait):
    def fn(q0, qd0, qT, qdT, p):
        q_plus, qd_plus, _ = model.heel_strike(_column(qT), _column(qdT), p)
        return xp.concat([_column(q0) - q_plus, _column(qd0) - qd_plus])

    fn.__doc__ = "(q(0), qd(0)) - heel_strike(q(T), qd(T)), rad and rad/s (10 rows)."
    return fn


def _landing(model: Gait, step_length: float | None, speed: float | None = None):
    """The landing condition at the step ``step_length`` (m), or, with None, at S = V T (the free step
    at the speed ``speed``, T read from the parameter mapping's ``"horizon"``)."""

    def fn(q0, qd0, qT, qdT, p):
        foot = model.swing_foot_position(_column(qT), p)
        target = step_length if step_length is not None else speed * p["horizon"]
        return xp.concat([foot[0, 0] - target, foot[1, 0]])

    fn.__doc__ = "Swing foot at T minus (S, 0), m (2 rows); a free step: S = V T."
    return fn


def _foot_height(model: Gait):
    def fn(response):
        return model.swing_foot_position(response.q, response.p)[1, :]

    fn.__doc__ = "Swing-foot height y, m."
    return fn


def _knee_flexion(model: Gait):
    def fn(response):
        phi = model.joint_angles(response.q)
        return xp.stack([phi[KNEE_ROWS[0], :], phi[KNEE_ROWS[1], :]], like=response.q)

    fn.__doc__ = "Stance and swing knee flexion, rad (>= 0: not hyperextended)."
    return fn


def _stance_force_cone(model: Gait, mu: float):
    def fn(response):
        F = model.stance_ground_force(response.q, response.qd, response.qdd, response.p)
        return xp.stack([F[1, :], mu * F[1, :] - F[0, :], mu * F[1, :] + F[0, :]], like=response.q)

    fn.__doc__ = "Fy, mu Fy - Fx, mu Fy + Fx, N (all >= 0: unilateral, inside the friction cone)."
    return fn


def _impact_conditions(model: Gait, mu: float):
    """Boundary-condition functions on the impact at T (all >= 0 when admissible)."""

    def impulse_friction(q0, qd0, qT, qdT, p):
        _, _, impulse = model.impact_velocities(_column(qT), _column(qdT), p)
        return xp.concat([mu * impulse[1, 0] - impulse[0, 0], mu * impulse[1, 0] + impulse[0, 0]])

    def impulse_up(q0, qd0, qT, qdT, p):
        _, _, impulse = model.impact_velocities(_column(qT), _column(qdT), p)
        return xp.concat([impulse[1, 0]])

    def foot_arrival(q0, qd0, qT, qdT, p):
        return xp.concat([-model.swing_foot_velocity(_column(qT), _column(qdT), p)[1, 0]])

    def trailing_takeoff(q0, qd0, qT, qdT, p):
        _, trailing, _ = model.impact_velocities(_column(qT), _column(qdT), p)
        return xp.concat([trailing[1, 0]])

    return impulse_friction, impulse_up, foot_arrival, trailing_takeoff


def step_problem(
    step_length: float = STEP_LENGTH,
    speed: float = SPEED,
    *,
    admissibility_constraints: bool = False,
    model: Gait | None = None,
) -> Problem:
    """The periodic step of the benchmark: T = step_length / speed.

    Parameters
    ----------
    step_length : float or "free"
        S, m: the swing foot lands at (S, 0). ``"free"``: the walker chooses its step at the given
        speed: the step time T is a decision variable (:class:`~dynopt_lite.problem.FreeHorizon`, from
        :data:`FREE_STEP_BOUNDS` / V, starting at the benchmark's step) and the foot lands at S = V T.
        The cost is then the effort per distance times the benchmark's step, (S_0 / S) integral of
        sum tau_i^2 dt, which equals the fixed step's cost at S = S_0: the free optimum costs no more.
    speed : float
        V, m/s; the step time is T = S / V.
    admissibility_constraints : bool
        Impose the admissibility conditions as constraints (see the module docstring).
    model : Gait, optional
        Default: the model with ``data/gait_5link.json``.
    """
    free = isinstance(step_length, str) and step_length == "free"
    checked = (("speed", speed),) if free else (("step_length", step_length), ("speed", speed))
    for name, value in checked:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"step_problem: {name} must be a real number (step_length: or 'free'); got {value!r}")
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"step_problem: {name} must be a finite number > 0; got {value!r}")
    model = Gait() if model is None else model
    if free:
        lower, upper = FREE_STEP_BOUNDS
        horizon = FreeHorizon(lower / float(speed), upper / float(speed), STEP_LENGTH / float(speed))
        step_length = None
    else:
        step_length, horizon = float(step_length), float(step_length) / float(speed)
    limits = model.torque_limits
    mu = float(model.task["friction_coefficient"])
    bcs = [
        BoundaryCondition("periodicity", _periodicity(model), 10),
        BoundaryCondition("landing", _landing(model, step_length, float(speed)), 2),
    ]
    path = [
        # not at t = 0 and T: periodicity and landing put the feet on the ground there
        PathConstraint("foot_clearance", _foot_height(model), 0.0, np.inf, ends=False),
        PathConstraint("knee_flexion", _knee_flexion(model), 0.0, MAX_KNEE_FLEXION, size=2),
    ]
    if admissibility_constraints:
        friction, up, arrival, takeoff = _impact_conditions(model, mu)
        bcs += [
            BoundaryCondition("impulse_friction", friction, 2, 0.0, np.inf),
            BoundaryCondition("impulse_up", up, 1, 0.0, np.inf),
            BoundaryCondition("foot_arrival", arrival, 1, 0.0, np.inf),
            BoundaryCondition("trailing_takeoff", takeoff, 1, 0.0, np.inf),
        ]
        path.append(PathConstraint("stance_force", _stance_force_cone(model, mu), 0.0, np.inf, size=3))
    return Problem(
        model,
        horizon,
        force_bounds=(-limits, limits),
        boundary_conditions=bcs,
        path_constraints=path,
        cost=Cost(integral=torque_effort if not free else _effort_per_benchmark_step(float(speed))),
        name="gait_step",
    )


# -- initial guess ------------------------------------------------------------------------------
def double_support(model: Gait, step_length: float) -> np.ndarray:
    """Heel-strike configuration, q (5,): feet at (0, 0) and (S, 0), both legs straight and
    symmetric (theta = -alpha on the stance side, +alpha on the swing side, with
    sin alpha = S / (2 (l_leg + l_thigh))), trunk upright."""
    p = model.parameters
    length = p["l_leg"] + p["l_thigh"]
    if not 0 < step_length < 2 * length:
        raise ValueError(
            f"double_support: step_length must lie in (0, {2 * length:.4g}) m (two leg lengths); got {step_length!r}"
        )
    alpha = np.arcsin(step_length / (2 * length))
    return np.array([-alpha, -alpha, 0.0, alpha, alpha])


def guess_trajectory(problem: Problem, clearance_knee: float = CLEARANCE_KNEE):
    """A walking-like trajectory t -> (q, qd, qdd, u) for the initial guess (not dynamically consistent).

    q moves from relabel(q_T) to q_T (q_T the double-support configuration of :func:`double_support`)
    along a cosine blend, with a swing-knee flexion bump ``clearance_knee sin^2(pi t / T)`` (rad) for
    foot clearance; u is the inverse dynamics of that motion, clipped to the torque bounds.
    With the default bump the swing foot rises to 25 cm but dips 2 cm below the ground late in the step
    (a bent knee on a leg reaching forward lowers the foot); IPOPT repairs that in the first iterations.
    """
    model, T = problem.model, problem.horizon
    step_length = _step_length_of(problem)
    qT = double_support(model, step_length)
    q0 = qT[::-1].copy()
    lower, upper = problem.force_bounds

    def at(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = np.pi / T
        s = (1 - np.cos(w * t)) / 2
        sd, sdd = w * np.sin(w * t) / 2, w**2 * np.cos(w * t) / 2
        b, bd, bdd = np.sin(w * t) ** 2, w * np.sin(2 * w * t), 2 * w**2 * np.cos(2 * w * t)
        knee = np.zeros((5, 1))
        knee[4] = -clearance_knee  # swing leg rotates back: knee flexion
        q = q0[:, None] + (qT - q0)[:, None] * s + knee * b
        qd = (qT - q0)[:, None] * sd + knee * bd
        qdd = (qT - q0)[:, None] * sdd + knee * bdd
        u = np.clip(model.inverse_dynamics(q, qd, qdd), lower[:, None], upper[:, None])
        return q, qd, qdd, u

    return at


def _step_length_of(problem: Problem) -> float:
    """S of a step problem, read back from its ``landing`` condition (upright: swing foot at the origin)."""
    for bc in problem.boundary_conditions:
        if bc.name == "landing":
            upright = np.zeros(problem.model.n)
            p = problem.parameters(problem.design_start())
            return -float(np.ravel(bc.fn(upright, upright, upright, upright, p))[0])
    raise ValueError(f"problem {problem.name!r} has no 'landing' boundary condition (not a step_problem)")


def initial_guess(problem: Problem, clearance_knee: float = CLEARANCE_KNEE):
    """The initial guess of a step problem for :func:`dynopt_lite.solve`: the callable of
    :func:`guess_trajectory` (pass it as ``initial_guess=``; IPOPT then starts with its default
    barrier parameter 0.1, which this rough guess needs)."""
    return guess_trajectory(problem, clearance_knee)


# -- admissibility --------------------------------------------------------------------------------
def admissibility(solution: Solution, samples_per_interval: int = 10) -> dict:
    """Admissibility of a step optimum (the benchmark's list), from the solution's own interpolant.

    Returns
    -------
    dict
        ``checks``: name -> bool for each of :data:`ADMISSIBILITY_CHECKS`; ``admissible``: all of
        them; and the values behind them: ``min_stance_vertical_force`` (N), ``max_stance_friction_ratio``
        |Fx/Fy| (over the samples), ``impulse`` (Ix, Iy) N s, ``impulse_friction_ratio``,
        ``arrival_velocity`` (vx, vy) of the swing foot at T (m/s), ``trailing_foot_velocity``
        (vx, vy) after impact (m/s), ``friction_coefficient``.
    """
    problem = solution.problem
    model: Gait = problem.model
    mu = float(model.task["friction_coefficient"])
    times = np.linspace(0.0, problem.horizon, (solution.nodes - 1) * samples_per_interval + 1)
    q, qd, qdd, _ = solution.interpolant(times)
    F = np.asarray(model.stance_ground_force(q, qd, qdd))
    # at the nodes too: the formulation's own accelerations there
    Fn = np.asarray(model.stance_ground_force(solution.q, solution.qd, solution.qdd))
    fy = np.concatenate([F[1], Fn[1]])
    fx = np.concatenate([F[0], Fn[0]])
    ratio = np.abs(fx) / np.where(fy > 0, fy, np.nan)
    qT, qdT = solution.q[:, -1:], solution.qd[:, -1:]
    _, trailing, impulse = (np.asarray(v)[:, 0] for v in model.impact_velocities(qT, qdT))
    arrival = np.asarray(model.swing_foot_velocity(qT, qdT))[:, 0]
    impulse_ratio = abs(impulse[0]) / impulse[1] if impulse[1] > 0 else np.inf
    max_ratio = float(np.nanmax(ratio)) if np.all(fy > 0) else np.inf
    tol = ADMISSIBILITY_TOLERANCE
    checks = {
        "stance_vertical_force": bool(fy.min() >= -tol),
        "stance_friction": bool(max_ratio <= mu + tol),
        "impulse_up": bool(impulse[1] > 0),
        "impulse_friction": bool(impulse_ratio <= mu + tol),
        "foot_arrival_downward": bool(arrival[1] <= tol),
        "trailing_foot_takeoff": bool(trailing[1] >= -tol),
    }
    return {
        "admissible": all(checks.values()),
        "checks": checks,
        "min_stance_vertical_force": float(fy.min()),
        "max_stance_friction_ratio": max_ratio,
        "impulse": impulse,
        "impulse_friction_ratio": float(impulse_ratio),
        "arrival_velocity": arrival,
        "trailing_foot_velocity": trailing,
        "friction_coefficient": mu,
    }


def resimulation_check(solution: Solution) -> dict:
    """The step re-simulated open loop (:meth:`Solution.verify` with ``window=math.inf``: forward
    dynamics from the solution's own initial state with its torque interpolant, stopped at T) against
    the two things the step must achieve. The walker is open-loop unstable, so these numbers grow
    with every error of the replay; the verdict of a row re-simulates in windows instead.

    Returns
    -------
    dict
        ``foot``: re-simulated swing foot (x, y) at T, m; ``landing_error``: foot minus (S, 0), m;
        ``landing_distance``: its norm, m; ``periodicity_residual_q`` (rad) and
        ``periodicity_residual_qd`` (rad/s): max abs of heel_strike(re-simulated q(T), qd(T)) minus the
        solution's initial state; ``grid_periodicity_residual``: the same at the solution's own grid
        end state (the NLP's constraint, SI mix).
    """
    problem = solution.problem
    model: Gait = problem.model
    trajectory = solution.verify(window=math.inf).trajectory
    q, qd, _, _ = trajectory(np.array([problem.horizon]))
    foot = np.asarray(model.swing_foot_position(q))[:, 0]
    error = foot - [_step_length_of(problem), 0.0]
    q_plus, qd_plus, _ = (np.asarray(v) for v in model.heel_strike(q, qd))
    grid = np.ravel(
        _periodicity(model)(
            solution.q[:, 0], solution.qd[:, 0], solution.q[:, -1], solution.qd[:, -1], model.parameters
        )
    )
    return {
        "foot": foot,
        "landing_error": error,
        "landing_distance": float(np.hypot(*error)),
        "periodicity_residual_q": float(np.max(np.abs(q_plus[:, 0] - solution.q[:, 0]))),
        "periodicity_residual_qd": float(np.max(np.abs(qd_plus[:, 0] - solution.qd[:, 0]))),
        "grid_periodicity_residual": float(np.max(np.abs(grid))),
    }


def verification_report(solution: Solution) -> dict:
    """The a-posteriori check of a step optimum as JSON types: ``{"verification": {...}}`` (the entry
    :mod:`dynopt_lite.compare` puts in a row), from :func:`resimulation_check` and :func:`admissibility`.

    ``landing_error_m`` (|foot(T) - (S, 0)| after the open-loop re-simulation of :meth:`Solution.verify`),
    ``final_foot_position`` (x, y, m), ``periodicity_residual_q_rad`` and ``periodicity_residual_qd_rad_s``
    (heel_strike of the re-simulated end state minus the solution's initial state),
    ``grid_periodicity_residual`` (the same at the grid), ``admissible`` and ``admissibility`` (name ->
    bool, :data:`ADMISSIBILITY_CHECKS`), and ``max_violation`` (worst violation of each constraint group
    in the re-simulation of :meth:`Solution.verify`, in windows sized from the walker's growth rate,
    the one the row's verdict judges; SI).
    """
    check = resimulation_check(solution)
    report = admissibility(solution)
    violations = solution.verify().max_violation
    return {
        "verification": {
            "landing_error_m": check["landing_distance"],
            "final_foot_position": [float(v) for v in check["foot"]],
            "periodicity_residual_q_rad": check["periodicity_residual_q"],
            "periodicity_residual_qd_rad_s": check["periodicity_residual_qd"],
            "grid_periodicity_residual": check["grid_periodicity_residual"],
            "admissible": bool(report["admissible"]),
            "admissibility": {name: bool(value) for name, value in report["checks"].items()},
            "max_violation": {name: float(value) for name, value in violations.items() if name != "initial_state"},
        }
    }


#: The periodic step's record for the harness, the report and the command line (:mod:`.registry`).
EXAMPLE = Example(
    name="gait",
    build=step_problem,
    problem_name="gait_step",
    default_nodes=DEFAULT_NODES,
    description="one periodic step of the planar five-link walker (least squared torques)",
    initial_guess=initial_guess,
    formulation_options=FORMULATION_OPTIONS,
    solver_options=SOLVER_OPTIONS,
    formulation_solver_options={"conventional": CONVENTIONAL_SOLVER_OPTIONS},
    verification=verification_report,
    table_key="landing_error_m",
    cost_unit="N^2 m^2 s",
    table_unit="m",
    table_note="cost in N^2 m^2 s; re-sim: the optimal torques re-simulated open loop from the solution's "
    "initial state (landing error in m; violations in SI)",
    parameters=(
        Parameter("speed", "--speed", "m/s", SPEED, 0.5, 2.0, f"the walking speed (step time {STEP_LENGTH:g} m / V)"),
        Parameter(
            "step_length",
            "--step",
            "m",
            STEP_LENGTH,
            FREE_STEP_BOUNDS[0],
            FREE_STEP_BOUNDS[1],
            "the step length S (step time S / V); 'free': the walker chooses it (a free final time)",
            words=("free",),
        ),
    ),
)

__all__ = [
    "EXAMPLE",
    "STEP_LENGTH",
    "SPEED",
    "DEFAULT_NODES",
    "FORMULATION_OPTIONS",
    "SOLVER_OPTIONS",
    "verification_report",
    "ADMISSIBILITY_CHECKS",
    "step_problem",
    "torque_effort",
    "admissibility",
    "initial_guess",
    "guess_trajectory",
    "double_support",
    "resimulation_check",
]
