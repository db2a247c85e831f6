"""The lifting task of the 9-DOF arm benchmark (``docs/arm_9dof.md``): predictive dynamics.

Find the joint torques tau(t) (the model's forces u, bounded by the torque limits) and the motion q(t)
of the right arm that carries a load from rest at q0 to rest with the grip point at a shelf target:

    minimize   integral_0^T  sum_i (tau_i / tau_max_i)^2 + w_a sum_i qdd_i^2  dt
    subject to inverse_dynamics(q, qd, qdd; m_load) - tau = 0          (the model residual)
               q(0) = q0, qd(0) = 0, qd(T) = 0                          (rest at both ends)
               grip_position(q(T)) = target                            ("final_grip_position", 3 rows)
               lower <= q(t_j) <= upper at every grid point            ("joint_range", 9 rows per point)
               -tau_max <= tau <= tau_max                              (force bounds)

with w_a = 1e-4 s^4 (the spec's regularization: without it the light distal segments leave the cost
surface nearly flat). Everything user-written here goes through :mod:`dynopt_lite.xp` (or the arm's
own functions, which do), so the same problem runs on the SciPy and the CasADi paths.

Torque activation (``activation=tau_a``, s, e.g. 0.04): the joint torques become first-order states
that follow their excitations e (the problem's forces, N m, within the same limits) with the time
constant tau_a (:class:`dynopt_lite.models.activation.ForceActivation`),

    tau' = (e - tau) / tau_a,       tau(0) = the static torques at q0 (the arm holds its posture),

and the cost penalizes the torque rate as well as the effort:

    integral_0^T  sum_i (tau_i / tau_max_i)^2 + w_r (tau'_i / tau_max_i)^2 + w_a qdd_i^2  dt

with w_r = ``rate_weight`` (s^2, default :data:`RATE_WEIGHT`). The torques are bounded by the limits
too (``state_bounds``). :func:`initial_guess` then starts the torques at the inverse dynamics of the
minimum-jerk path and the excitations at tau + tau_a tau' of it, so that the activation dynamics hold
along the guess. Such a problem is verified with :meth:`Solution.verify` (windows sized from the growth
rates of the whole state, torques included); :func:`verification_report` judges the base task only.

Initial guess
-------------
The built-in guesses are poor for this task: "simulation" lets the arm fall under gravity with zero
torques and "interpolation" stays at q0 (the final posture is not given). :func:`initial_guess` gives
a better one: a small bounded least-squares inverse kinematics (:func:`target_posture`) picks a final
posture that reaches the target, a minimum-jerk (quintic) path in joint space joins q0 to it at rest,
and the torques are the inverse dynamics of that path. The guess is a callable t -> (q, qd, qdd, u),
which ``solve`` accepts as ``initial_guess=`` (IPOPT then starts from its default barrier parameter,
as from any guess that is not a successful Solution). The guess matters: from "simulation" IPOPT
needs many times the iterations and can end in another local minimum (benchmarks/README.md, "Arm",
has the measurements).

Verification
------------
The arm is open-loop unstable along the optimal motion: with the torques held fixed, the linearized
dynamics has real eigenvalues of 18-25 1/s at every grid point (:func:`open_loop_growth_rates`; the
fastest mode is the forearm rotation, whose inertia is tiny because the load sits on its axis, coupled
to wrist flexion). Replaying the optimal torques over the whole second without feedback, as
:meth:`Solution.verify` does, amplifies any error, the integrator's included, by about e^20: the
re-simulated grip lands decimetres from the target for every formulation and grid, and a tiny
perturbation of the initial state alone grows by orders of magnitude (benchmarks/README.md, "Arm",
has the values).
The meaningful check is :func:`resimulate_windows`: re-simulate in windows started from the grid
states (0.1 s windows: amplification about e^2.5), which measures the transcription's own defects.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from .. import xp
from ..models.activation import ForceActivation
from ..models.arm import N_JOINTS, Arm, ArmData, forward_dynamics, grip_position, inverse_dynamics
from ..problem import BoundaryCondition, Cost, PathConstraint, Problem
from ..results import Solution
from ..simulation import ReplayDiverged, dop853, growth_rates
from .registry import Example, Parameter

TARGET = (0.45, -0.20, 0.25)
#: Default grid of the command line and :mod:`dynopt_lite.compare` (that of ``tests/examples/test_arm_task.py``
#: and lesson 10): a grid on which the formulations agree on the effort and the windowed
#: re-simulations (:func:`verification_report`) end within 1 cm of the target (benchmarks/README.md,
#: "Arm", has the values).
DEFAULT_NODES = 21
#: Formulation options of the command line and the harness: TR and HS with the accelerations as
#: variables, as in the tests and lesson 10: from :func:`initial_guess` IPOPT reaches the same optima
#: as with eliminated accelerations in far fewer iterations (benchmarks/README.md, "Arm").
FORMULATION_OPTIONS = {"tr": {"accelerations": "variables"}, "hs": {"accelerations": "variables"}}
#: Window length of the re-simulation of :func:`verification_report`, s (amplification about e^2.5).
WINDOW_S = 0.1
#: Converged effort J* of the default lift (2 kg, 1 s, :data:`TARGET`), s: Richardson extrapolation of TR,
#: CD and Spline from 41 and 81 nodes (the grid study of ``tests/examples/test_arm_task.py``).
EFFORT_REFERENCE = 0.037013
#: Spread of those three extrapolations (0.0370127 to 0.0370133), s: how well J* is known.
EFFORT_REFERENCE_SPREAD = 6e-7
#: Default weight w_r of the torque-rate term with torque activation, s^2 (per (tau'/tau_max)^2): the
#: rate term then costs about as much as the effort for the torque changes of a one-second lift.
RATE_WEIGHT = 1e-3


def lifting_problem(
    load_mass: float = 2.0,
    duration: float = 1.0,
    target=TARGET,
    acceleration_weight: float = 1e-4,
    activation: float | None = None,
    rate_weight: float = RATE_WEIGHT,
) -> Problem:
    """The spec's lifting task as a Problem (no design variables: an optimal-control problem).

    Parameters
    ----------
    load_mass : float
        Point mass carried at the grip point, kg.
    duration : float
        Duration T of the motion, s.
    target : 3 floats
        Final grip-point position in the world frame (x forward, y left, z up, origin at the SC
        joint), m.
    acceleration_weight : float
        Weight w_a of the acceleration term of the cost, s^4 (per (rad/s^2)^2).
    activation : float or None
        None: the torques are the forces. A time constant tau_a > 0 (s): first-order torque
        activation (see the module docstring).
    rate_weight : float
        Weight w_r of the torque-rate term with activation, s^2 (>= 0).
    """
    arm = Arm(load_mass=load_mass)
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target must be 3 finite coordinates in m; got {target!r}")
    if not np.isfinite(acceleration_weight) or acceleration_weight < 0:
        raise ValueError(f"acceleration_weight must be finite and >= 0; got {acceleration_weight!r}")
    limits = arm.torque_limits.copy()
    q0, rest = arm.task["q_initial"].copy(), np.zeros(arm.n)

    def final_grip_position(q_start, qd_start, q_end, qd_end, p):
        grip = grip_position(q_end, model=arm)
        return xp.flatten(grip) - xp.vector(target, like=grip)

    def effort(response):
        total = 0.0
        for i in range(arm.n):
            total = total + (response.u[i, :] / float(limits[i])) ** 2
            if acceleration_weight:
                total = total + acceleration_weight * response.qdd[i, :] ** 2
        return total

    model, initial_state, extra = arm, (q0, rest), {}
    if activation is not None:
        if not np.isfinite(rate_weight) or rate_weight < 0:
            raise ValueError(f"rate_weight must be finite and >= 0 (s^2); got {rate_weight!r}")
        model = ForceActivation(arm, activation)
        hold = np.asarray(inverse_dynamics(q0, rest, rest, load_mass, model=arm), dtype=float).ravel()
        initial_state, extra = (q0, rest, hold), {"state_bounds": (-limits, limits)}

        def effort(response):  # noqa: F811 - the torques are the states x; their rate from the model
            torque, p = response.x, response.p
            rate = model.state_derivative(response.t, response.q, response.qd, torque, response.u, p)
            total = 0.0
            for i in range(arm.n):
                scale = float(limits[i])
                total = total + (torque[i, :] / scale) ** 2 + rate_weight * (rate[i, :] / scale) ** 2
                if acceleration_weight:
                    total = total + acceleration_weight * response.qdd[i, :] ** 2
            return total

    return Problem(
        model,
        duration,
        force_bounds=(-limits, limits),
        initial_state=initial_state,
        **extra,
        final_state=(None, rest),
        boundary_conditions=[BoundaryCondition("final_grip_position", final_grip_position, 3)],
        path_constraints=[PathConstraint("joint_range", lambda r: r.q, arm.lower, arm.upper, arm.n)],
        cost=Cost(integral=effort),
        name="arm_lifting" if activation is None else "arm_lifting_activation",
    )


def target_grip(problem: Problem) -> np.ndarray:
    """The target of the problem's "final_grip_position" condition, m (read back from the condition)."""
    bc = next(b for b in problem.boundary_conditions if b.name == "final_grip_position")
    zeros = np.zeros(problem.model.n)
    return grip_position(zeros, model=problem.model) - bc.fn(zeros, zeros, zeros, zeros, {})


def target_posture(problem: Problem, margin: float = 0.05, regularization: float = 0.003) -> np.ndarray:
    """A final posture that puts the grip on the target: bounded least-squares inverse kinematics.

    Minimizes |grip(q) - target|^2 + regularization^2 |q - q0|^2 (the least joint travel, a unique
    answer for the redundant arm) over the joint ranges shrunk by ``margin`` rad (an interior start
    for interior-point solvers). Returns q (9,), rad.
    """
    arm, target = problem.model, target_grip(problem)
    q0 = problem.initial_state[0]
    lower, upper = arm.lower + margin, arm.upper - margin

    def residual(q):
        return np.concatenate([grip_position(q, model=arm) - target, regularization * (q - q0)])

    start = np.clip(q0, lower, upper)
    start[2] = np.clip(1.0, lower[2], upper[2])  # shoulder flexed forward: the target is in front
    return least_squares(residual, start, bounds=(lower, upper), xtol=1e-12, ftol=1e-12).x


def minimum_jerk(q_start, q_end, duration: float, load_mass: float, model=None):
    """Rest-to-rest quintic path q_start -> q_end in joint space, as a callable t -> (q, qd, qdd, u)
    with u the inverse dynamics of the path (N m)."""
    q_start, q_end = np.asarray(q_start, dtype=float), np.asarray(q_end, dtype=float)
    delta = (q_end - q_start)[:, None]

    def at(t):
        s = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) / duration, 0.0, 1.0)[None, :]
        q = q_start[:, None] + delta * (10 * s**3 - 15 * s**4 + 6 * s**5)
        qd = delta * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
        qdd = delta * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
        return q, qd, qdd, inverse_dynamics(q, qd, qdd, load_mass, model=model)

    return at


def initial_guess(problem: Problem, q_final=None):
    """The minimum-jerk guess toward :func:`target_posture` for ``initial_guess=`` of
    :func:`dynopt_lite.solve`: a callable t -> (q, qd, qdd, u), torques clipped to the force bounds.
    With torque activation the torques are the states (its ``states(t)``) and u the excitations
    tau + tau_a tau' of the path (see the module docstring)."""
    arm = problem.model
    q_final = target_posture(problem) if q_final is None else np.asarray(q_final, dtype=float)
    path = minimum_jerk(problem.initial_state[0], q_final, problem.horizon, arm.parameters["load_mass"], model=arm)
    lower, upper = problem.force_bounds

    def trajectory(t):
        q, qd, qdd, u = path(t)
        return q, qd, qdd, np.clip(u, lower[:, None], upper[:, None])

    if not arm.nx:
        return trajectory
    tau_a, step = arm.parameters["activation_time_constant"], 1e-4 * problem.horizon

    def torques(t):
        return np.clip(path(t)[3], lower[:, None], upper[:, None])

    def excited(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd, u = path(t)
        rate = (torques(t + step) - torques(t - step)) / (2 * step)
        return q, qd, qdd, np.clip(torques(t) + tau_a * rate, lower[:, None], upper[:, None])

    excited.states = torques
    return excited


def grip_error(solution: Solution) -> dict:
    """Final grip-point errors of a solution, m, through :meth:`Solution.verify` with one open-loop
    window (``window=math.inf``).

    Returns the Euclidean distance to the target at the grid (``"grid"``) and after the open-loop
    re-simulation (``"simulated"``), the worst component after it (``"simulated_component"``, the
    verification's max_violation["final_grip_position"]) and the re-simulated grip point itself
    (``"simulated_position"``, world frame, (3,)). For this unstable task the re-simulated
    values are dominated by the amplification of small errors (see the module docstring;
    benchmarks/README.md, "Arm", has the values): use :func:`resimulate_windows` to judge a
    transcription.
    """
    arm, target = solution.problem.model, target_grip(solution.problem)
    verification = solution.verify(window=math.inf)
    q_end = verification.trajectory(np.array([solution.problem.horizon]))[0][:, 0]
    simulated = grip_position(q_end, model=arm)
    return {
        "grid": float(np.linalg.norm(grip_position(solution.q[:, -1], model=arm) - target)),
        "simulated": float(np.linalg.norm(simulated - target)),
        "simulated_component": float(verification.max_violation["final_grip_position"]),
        "simulated_position": np.asarray(simulated, dtype=float),
    }


# -- re-simulation in windows (the arm is open-loop unstable: see the module docstring) ---------
def open_loop_growth_rates(solution: Solution) -> np.ndarray:
    """Largest real part of the eigenvalues of the open-loop linearization (torques held fixed),
    1/s, at every grid point: x = (q, qd), d(delta x)/dt = [[0, I], [dqdd/dq, dqdd/dqd]] delta x
    (:func:`dynopt_lite.simulation.growth_rates`, from which :meth:`Solution.verify` sizes its windows).

    Positive values mean that small errors grow like exp(rate t) when the optimal torques are
    replayed without feedback (``verify(window=math.inf)``).
    """
    return growth_rates(solution.problem, solution.design_vector, solution.t, solution.q, solution.qd, solution.u)


@lru_cache(maxsize=4)
def _forward_dynamics_function(data: ArmData) -> ca.Function:
    """Forward dynamics (q, qd, tau, load_mass) -> qdd as a CasADi Function of the arm's own
    equations (the same code as :func:`dynopt_lite.models.arm.forward_dynamics`, evaluated by CasADi,
    which is faster than the NumPy path for one time point: benchmarks/README.md, "Arm")."""
    q, qd, tau = (ca.SX.sym(name, N_JOINTS) for name in ("q", "qd", "tau"))
    load = ca.SX.sym("load_mass")
    return ca.Function("arm_forward_dynamics", [q, qd, tau, load], [forward_dynamics(q, qd, tau, load, model=data)])


def resimulate_windows(solution: Solution, windows: int = 1, rtol: float = 1e-10, atol: float = 1e-12) -> dict:
    """Re-simulate the solution's torques in ``windows`` consecutive windows, each started from the
    solution's own grid state at the window's first node.

    ``windows = 1`` is the open-loop check of :meth:`Solution.verify`; ``windows = N`` restarts at every
    node, so it measures the local (one-interval) defects of the transcription. The torques are the
    formulation's force interpolant, as in ``verify``; with torque activation (``activation=tau_a``)
    that interpolant holds the excitations, and the torques are the first-order states, integrated
    with the joints by the model's own :meth:`~dynopt_lite.models.activation.ForceActivation.state_derivative`
    from the solution's grid torques at each window's start. Window boundaries are grid nodes
    (``windows`` must divide N).

    Returns
    -------
    dict with
        ``state_defect`` : worst |q_sim - q_grid| at the window ends, rad
        ``grip_distance`` : |grip(q_sim(T)) - target| of the last window, m
        ``final_speed`` : max |qd_sim(T)|, rad/s
        ``grip_position`` : grip(q_sim(T)) of the last window, world frame, m (3,)
        ``segments`` : list of (t, q) per window, the re-simulated joint angles (s; rad, (9, k))
        ``diverged`` : "" or, when a window's replay ran away (:class:`~dynopt_lite.simulation.ReplayDiverged`),
        where it stopped; the distances and the speed are then inf
        ``evaluations`` : the most right-hand-side evaluations one window used (the budget when one
        ran away)
    """
    arm, problem = solution.problem.model, solution.problem
    N = solution.nodes - 1
    if not isinstance(windows, int) or windows < 1 or N % windows:
        raise ValueError(f"windows must be a positive divisor of the number of intervals N = {N}; got {windows!r}")
    fd, load = _forward_dynamics_function(arm.data), float(arm.parameters["load_mass"])
    params, joints = problem.parameters(solution.design_vector), slice(0, N_JOINTS)
    speeds, torques = slice(N_JOINTS, 2 * N_JOINTS), slice(2 * N_JOINTS, None)

    def force(t):
        return np.ravel(solution.interpolant(np.array([t]))[3])

    def rhs(t, y):
        u = force(t)
        if not arm.nx:  # the forces are the joint torques
            return np.concatenate([y[speeds], fd(y[joints], y[speeds], u, load).full().ravel()])
        # torque activation: the torques are the states, u their excitations
        q, qd, tau = y[joints], y[speeds], y[torques]
        rates = arm.state_derivative(np.array([t]), q[:, None], qd[:, None], tau[:, None], u[:, None], params)
        return np.concatenate([qd, fd(q, qd, tau, load).full().ravel(), np.ravel(rates)])

    step, defect, x_end, segments, evaluations = N // windows, 0.0, None, [], 0
    for first in range(0, N, step):
        last = first + step
        start = [solution.q[:, first], solution.qd[:, first]] + ([solution.x[:, first]] if arm.nx else [])
        x0 = np.concatenate(start)
        try:
            ode = dop853(rhs, (solution.t[first], solution.t[last]), x0, rtol, atol)
        except ReplayDiverged as err:
            return _diverged(err, segments)
        x_end, evaluations = ode.y[:, -1], max(evaluations, int(ode.nfev))
        segments.append((ode.t, ode.y[joints]))
        defect = max(defect, float(np.max(np.abs(x_end[joints] - solution.q[:, last]))))
    grip = grip_position(x_end[joints], model=arm)
    return {
        "state_defect": defect,
        "grip_distance": float(np.linalg.norm(grip - target_grip(problem))),
        "final_speed": float(np.max(np.abs(x_end[speeds]))),
        "grip_position": np.asarray(grip, dtype=float),
        "segments": segments,
        "diverged": "",
        "evaluations": evaluations,
    }


def _diverged(err, segments) -> dict:
    """The result of :func:`resimulate_windows` when a window's replay ran away: no end state, so
    every distance is infinite (the task is not met), and ``diverged`` says where it stopped."""
    return {
        "state_defect": math.inf,
        "grip_distance": math.inf,
        "final_speed": math.inf,
        "grip_position": np.full(3, np.nan),
        "segments": segments,
        "diverged": str(err),
        "evaluations": err.budget,
    }


# -- the verification entry of the command line and dynopt_lite.compare ---------------------------
def window_count(intervals: int, horizon: float, window: float = WINDOW_S) -> int:
    """The fewest windows for :func:`resimulate_windows` that divide the ``intervals`` N of the grid and
    last at most ``window`` s each; N (restart at every node) when no coarser divisor qualifies."""
    if not isinstance(intervals, (int, np.integer)) or intervals < 1:
        raise ValueError(f"intervals must be a positive integer; got {intervals!r}")
    if not np.isfinite(window) or window <= 0:
        raise ValueError(f"window must be a finite number of seconds > 0; got {window!r}")
    needed = int(np.ceil(horizon / window - 1e-9))
    return next((w for w in range(max(needed, 1), intervals + 1) if intervals % w == 0), int(intervals))


def verification_report(solution: Solution, window: float = WINDOW_S) -> dict:
    """The a-posteriori check of a lifting optimum as JSON types: ``{"final_grip_position": [x, y, z],
    "verification": {...}}`` (the entries :mod:`dynopt_lite.compare` adds to a row).

    ``final_grip_position`` (m, world frame) and the verification's first entries come from
    :func:`resimulate_windows` with windows of at most ``window`` s (:func:`window_count`), the
    project's check of this unstable task:

    - ``final_grip_error_m``: |grip(T) - target|; ``state_defect_rad``: worst |q_sim - q_grid| at the
      window ends; ``final_speed_rad_s``: max |qd_sim(T)|; ``windows``, ``window_s``;
    - ``max_violation``: the groups this re-simulation judges, ``final_grip_position`` (worst
      component, m) and ``final_state`` (max |qd_sim(T)|, rad/s); ``joint_range`` between the grid
      points only appears in the open-loop entry below.

    Then, labelled ``open_loop_``, the replay of the torques over the whole horizon without restarts
    (:meth:`Solution.verify`, through :func:`grip_error`): ``open_loop_final_grip_position``,
    ``open_loop_final_grip_error_m``, ``open_loop_max_violation`` (every group of ``verify``) and
    ``open_loop_min_growth_rate_1_s`` (the smallest of :func:`open_loop_growth_rates` along the grid).
    The replay ends decimetres off for every formulation (errors grow like exp(20 t)): reported for
    honesty, not a measure of the transcription. Also ``grid_final_grip_error_m``, the error at the last grid node.
    """
    problem = solution.problem
    target = target_grip(problem)
    intervals = int(solution.nodes) - 1
    windows = window_count(intervals, problem.horizon, window)
    windowed = resimulate_windows(solution, windows=windows)
    open_loop = grip_error(solution)
    check = solution.verify(window=math.inf)
    grip = windowed["grip_position"]
    verification = {
        "final_grip_error_m": windowed["grip_distance"],
        "state_defect_rad": windowed["state_defect"],
        "final_speed_rad_s": windowed["final_speed"],
        "windows": int(windows),
        "window_s": float(problem.horizon / windows),
        "max_violation": {
            "final_grip_position": float(np.max(np.abs(grip - target))),
            "final_state": windowed["final_speed"],
        },
        "grid_final_grip_error_m": open_loop["grid"],
        "open_loop_final_grip_position": [float(v) for v in open_loop["simulated_position"]],
        "open_loop_final_grip_error_m": open_loop["simulated"],
        "open_loop_max_violation": {
            name: float(value) for name, value in check.max_violation.items() if name != "initial_state"
        },
        "open_loop_min_growth_rate_1_s": float(np.min(open_loop_growth_rates(solution))),
    }
    return {"final_grip_position": [float(v) for v in grip], "verification": verification}


#: The lifting task's record for the harness, the report and the command line (:mod:`.registry`).
EXAMPLE = Example(
    name="arm",
    build=lifting_problem,
    problem_name="arm_lifting",
    default_nodes=DEFAULT_NODES,
    description="the 9-DOF arm lifting a load to a shelf target (predictive dynamics, least effort)",
    initial_guess=initial_guess,
    formulation_options=FORMULATION_OPTIONS,
    verification=verification_report,
    table_key="final_grip_error_m",
    extra_row_keys=("final_grip_position",),
    cost_unit="s",
    table_unit="m",
    table_note="cost: the effort (s); re-sim: the optimal torques re-simulated in windows of about 0.1 s "
    "(verification.window_s), each started from the grid state (the arm is open-loop unstable: a "
    "replay over the whole second ends decimetres off; see verification.open_loop_* in --json); "
    "violations in m, rad/s",
    parameters=(Parameter("load_mass", "--load", "kg", 2.0, 0.0, 10.0, "the load mass carried at the grip point"),),
)
