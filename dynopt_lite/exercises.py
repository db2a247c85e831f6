"""Reference answers of the lessons' exercises, computed by the library, for :func:`dynopt_lite.course.check`.

One function per exercise ``"NN.k"`` (lesson NN, exercise k), registered with
:func:`dynopt_lite.course.exercise`: what the student passes, the tolerance, a hint that does not give
the answer away. Each reference is computed from the example modules and the formulations (never a
typed result) on the grid the lesson uses (:func:`dynopt_lite.course.grid`), so it holds in the fast
and the full mode. References that need a solve solve once per session (:func:`course.reference_answer`
caches them).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .course import exercise, grid

# -- shared solves ---------------------------------------------------------------------------------


@cache
def _isolator_solution(formulation: str, nodes: int, limit: float | None = None, backend: str = "casadi"):
    from . import api
    from .examples.oscillator import isolator_problem

    problem = isolator_problem() if limit is None else isolator_problem(displacement_limit=limit)
    return api.solve(problem, formulation, nodes, backend=backend)


def _nodal_error(formulation: str, nodes: int, which: int = 0, **options) -> float:
    from . import api
    from .examples.oscillator import simulation_problem
    from .models import oscillator_exact

    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    result = api.simulate_formulation(problem, formulation, nodes, **options)
    exact = oscillator_exact(result.t, q0, v0, **problem.model.parameters)[which]
    return float(np.max(np.abs((result.q, result.qd)[which][0] - exact)))


def _order(formulation: str, coarse: int, fine: int, which: int = 0, **options) -> float:
    return float(
        np.log2(_nodal_error(formulation, coarse, which, **options) / _nodal_error(formulation, fine, which, **options))
    )


# -- 00 start here ---------------------------------------------------------------------------------
@exercise(
    "00.1",
    "(n_variables, n_equality, n_inequality) of the TR solve at 51 nodes",
    "q and qd at every node, the two design variables and beta; the defects are two per interval, "
    "plus the initial conditions; count the inequality rows per node (one for |q|, two for the peak).",
)
def _ex_00_1():
    stats = _isolator_solution("tr", 51).stats
    return (stats["n_variables"], stats["n_equality"], stats["n_inequality"])


@exercise(
    "00.2",
    "the ratio of trust-constr's iterations to IPOPT's on the TR solve at 51 nodes",
    "read solution.stats['iterations'] of both solves (the same problem, grid and start).",
    rtol=0.1,
)
def _ex_00_2():
    scipy_solution = _isolator_solution("tr", 51, backend="scipy")
    return scipy_solution.stats["iterations"] / _isolator_solution("tr", 51).stats["iterations"]


@exercise(
    "00.3",
    "the optimal cost (N) of the HS solve at 101 nodes, warm-started from the TR solution",
    "a warm start changes the iterations, not the optimum: compare with the cold HS solve.",
    rtol=1e-6,
)
def _ex_00_3():
    return _isolator_solution("hs", 101).cost


# -- 01 the dynamic response problem ---------------------------------------------------------------
@exercise(
    "01.1",
    "(peak force at the 0.4 m limit, peak force at the 0.6 m limit), N, HS at 101 nodes",
    "solve isolator_problem(displacement_limit=...) with HS on 101 nodes; more room should cost less force.",
    rtol=1e-4,
)
def _ex_01_1():
    return (_isolator_solution("hs", 101, 0.4).cost, _isolator_solution("hs", 101, 0.6).cost)


@exercise(
    "01.2",
    "the peak force (N) of your best feasible grid design",
    "keep only designs with max |q| <= the limit; a fine enough grid comes within 5 % above the optimum.",
    rtol=0.025 / 1.025,
)
def _ex_01_2():
    # right: between the verified optimum and 5 % above it (the midpoint, +- 2.5 % of the optimum)
    return 1.025 * _isolator_solution("hs", 101).verify().peak


@exercise(
    "01.3",
    "the relative increase of the optimal peak force caused by the acceleration limit",
    "a_max is 0.9 times the largest |qdd| of the HS optimum at its nodes; compare the two optimal costs.",
    rtol=0.01,
)
def _ex_01_3():
    from . import api
    from .examples.oscillator import isolator_problem
    from .problem import PathConstraint

    reference = _isolator_solution("hs", 101)
    a_max = 0.9 * float(np.max(np.abs(reference.qdd)))
    problem = isolator_problem()
    acceleration = PathConstraint("acceleration", lambda r: r.qdd[0, :], -a_max, a_max)
    limited = problem.replace(path_constraints=(*problem.path_constraints, acceleration))
    return api.solve(limited, "hs", 101, initial_guess=reference).cost / reference.cost - 1


# -- 02 the conventional formulation ---------------------------------------------------------------
@exercise(
    "02.1",
    "log10 of the best relative step delta of the central differences (an integer, e.g. -3)",
    "plot the error against delta on log axes: the minimum sits where truncation (slope 2) meets "
    "round-off (slope -1), near the cube root of the machine epsilon.",
    atol=1.0,
)
def _ex_02_1():
    from .examples.oscillator import isolator_problem
    from .formulations.conventional import design_gradients

    problem = isolator_problem()

    def stacked(result):
        return np.vstack([result.cost_gradient, result.constraint_jacobian])

    reference = stacked(design_gradients(problem, nodes=101, method="direct"))
    steps = 10.0 ** -np.arange(1, 13)
    errors = [
        np.linalg.norm(stacked(design_gradients(problem, nodes=101, method="fd", fd_step=step)) - reference)
        for step in steps
    ]
    return float(np.log10(steps[int(np.argmin(errors))]))


@exercise(
    "02.2",
    "(variables of the nested problem, variables of TR, Newmark simulations of the nested SLSQP "
    "solve with direct gradients) at 101 nodes",
    "the nested optimizer sees the design and beta only; TR adds q and qd at every node; "
    "solution.stats['simulations'] counts the integrations.",
)
def _ex_02_2():
    from .api import solve
    from .examples.oscillator import isolator_problem

    problem = isolator_problem()
    nested = solve(
        problem, "conventional", nodes=101, backend="scipy", solver="slsqp", formulation_options={"gradient": "direct"}
    )
    return (
        nested.stats["n_variables"],
        _isolator_solution("tr", 101).stats["n_variables"],
        nested.stats["simulations"],
    )


# -- 03 optimality conditions ----------------------------------------------------------------------
@exercise(
    "03.1",
    "dJ*/dd (N/m), the change of the optimal peak force per metre of initial displacement d at d = 0, HS at 101 nodes",
    "either difference two optima re-solved at d = +-1e-3 m, or read it off one solve: the sensitivity "
    "theorem links it to the multiplier of the initial_state group's first row (mind the sign).",
    rtol=0.02,
)
def _ex_03_1():
    return float(-_isolator_solution("hs", 101).multipliers["initial_state"][0])


@exercise(
    "03.2",
    "the multiplier nu_k of the stiffness's upper bound (N per N/m) when k_max is 0.8 times the optimal k, HS at "
    "101 nodes",
    "narrow the bound with dataclasses.replace on problem.design; the multiplier is in "
    "solution.multipliers['bounds:design'] and equals -dJ*/dk_max.",
    rtol=0.02,
)
def _ex_03_2():
    from dataclasses import replace

    from . import api
    from .examples.oscillator import isolator_problem

    problem = isolator_problem()
    k_max = 0.8 * _isolator_solution("hs", 101).design["k"]
    design = [
        replace(variable, upper=k_max, start=(variable.lower + k_max) / 2) if variable.name == "k" else variable
        for variable in problem.design
    ]
    bounded = api.solve(problem.replace(design=design), "hs", 101)
    return float(bounded.multipliers["bounds:design"][[v.name for v in design].index("k")])


@exercise(
    "03.3",
    "(price of rattle space of TR, of HS, of CD), N/m, each on 101 nodes",
    "multiplier_sum(solution, 'displacement') of each solve; the three agree to a few per cent.",
    rtol=1e-3,
)
def _ex_03_3():
    from .multipliers import multiplier_sum

    return tuple(multiplier_sum(_isolator_solution(name, 101), "displacement") for name in ("tr", "hs", "cd"))


# -- 04 first-order collocation --------------------------------------------------------------------
@exercise(
    "04.1",
    "(order of TR's velocity error, order of HS's velocity error) between 201 and 401 nodes",
    "log2 of the ratio of the errors of qd at the grid points on two grids that halve h.",
    atol=0.15,
)
def _ex_04_1():
    return (_order("tr", 201, 401, which=1), _order("hs", 201, 401, which=1))


@exercise(
    "04.2",
    "the number of nodes TR needs to match the error of HS at 51 nodes",
    "fit C in e = C h^2 on TR at 101 nodes, solve C h^2 = e_HS(51) for h, nodes = T / h + 1.",
    rtol=0.05,
)
def _ex_04_2():
    from .examples.oscillator import simulation_problem

    horizon = simulation_problem().horizon
    constant = _nodal_error("tr", 101) / (horizon / 100) ** 2
    return int(np.ceil(horizon / np.sqrt(_nodal_error("hs", 51) / constant))) + 1


@exercise(
    "04.3",
    "the number of constraint-Jacobian nonzeros of TR with accelerations as variables at 101 nodes",
    "count the unknowns each row touches: both defects, the residual at every node, the initial conditions.",
)
def _ex_04_3():
    from .api import transcribe
    from .examples.oscillator import simulation_problem
    from .nlp import NLP

    transcription = transcribe(simulation_problem(), "tr", 101, accelerations="variables")
    return int(NLP(transcription, transcription.layout.pack({}), scaling=False).constraint_jacobian_pattern().nnz)


# -- 05 write a transcription ----------------------------------------------------------------------
def _double_integrator(weight: float = 0.0):
    from .examples.double_integrator import double_integrator_problem
    from .problem import Cost

    problem = double_integrator_problem()
    if weight == 0.0:
        return problem
    return problem.replace(cost=Cost(integral=lambda response: response.u[0, :] ** 2 + weight * response.q[0, :] ** 2))


@exercise(
    "05.1",
    "the optimal cost J_h (N^2 s) of your CD transcription of the double integrator on 21 nodes",
    "CD's cost is the trapezoidal rule of u^2 over the N + 1 nodes; it comes out a little below 12 / T^3.",
    rtol=1e-6,
)
def _ex_05_1():
    from .api import solve

    return solve(_double_integrator(), "cd", 21).cost


@exercise(
    "05.2",
    "(observed cost order of TR, of HS) between 20 and 40 intervals for the cost integral of u^2 + 400 x^2, "
    "the reference an HS solve on 640 intervals",
    "log2(|J_20 - J_ref| / |J_40 - J_ref|) for each formulation; only the cost lines of your functions change.",
    atol=0.15,
)
def _ex_05_2():
    from .api import solve

    problem = _double_integrator(400.0)
    reference = solve(problem, "hs", 641).cost
    errors = {name: [abs(solve(problem, name, n + 1).cost - reference) for n in (20, 40)] for name in ("tr", "hs")}
    return tuple(float(np.log2(coarse / fine)) for coarse, fine in errors.values())


@exercise(
    "05.3",
    "the (common) value of the multipliers of TR's position defects on 20 intervals",
    "stationarity in x_k makes them all equal; compare their value with the costate p_x = 24 / T^3.",
    rtol=1e-4,
)
def _ex_05_3():
    from .api import solve

    return float(np.mean(solve(_double_integrator(), "tr", 21).multipliers["defect_q"]))


# -- 06 second-order formulations I ----------------------------------------------------------------
@exercise(
    "06.1",
    "(measured order of Newmark with beta = 1/6, gamma = 1/2 between 201 and 401 nodes, "
    "its error at 401 nodes divided by average acceleration's)",
    "gamma decides the order; beta changes the error constant. Measure both errors against the closed form.",
    rtol=0.05,
)
def _ex_06_1():
    linear = _nodal_error("newmark", 401, beta=1 / 6, gamma=0.5)
    return (_order("newmark", 201, 401, beta=1 / 6, gamma=0.5), linear / _nodal_error("newmark", 401))


@exercise(
    "06.2",
    "q at the last node (m) of your explicit central-difference march on 101 nodes",
    "start from q_-1 = q_0 - h qd_0 + h^2 qdd_0 / 2 and solve each equation of motion for q_(j+1).",
    rtol=1e-9,
    atol=1e-12,
)
def _ex_06_2():
    from .api import simulate_formulation
    from .examples.oscillator import simulation_problem

    return float(simulate_formulation(simulation_problem(), "cd", 101).q[0, -1])


@exercise(
    "06.3",
    "the name of the formulation (cd, newmark, tr or hs) with the fewest variables at 101 nodes",
    "count the unknowns per node of each formulation; the fictitious nodes add two.",
)
def _ex_06_3():
    from .api import transcribe
    from .examples.oscillator import isolator_problem

    problem = isolator_problem()
    sizes = {name: transcribe(problem, name, 101).layout.size for name in ("cd", "newmark", "tr", "hs")}
    return min(sizes, key=sizes.get)


# -- 07 second-order formulations II ---------------------------------------------------------------
@exercise(
    "07.1",
    "(order of Hermite's q, order of Hermite's qdd) at the interval midpoints, 201 -> 401 nodes",
    "evaluate the solution's interpolant at the midpoints and compare with the closed form.",
    atol=0.15,
)
def _ex_07_1():
    from .api import simulate_formulation
    from .examples.oscillator import simulation_problem
    from .models import oscillator_exact

    problem = simulation_problem()
    q0, v0 = problem.initial_state[0][0], problem.initial_state[1][0]
    errors = []
    for nodes in (201, 401):
        result = simulate_formulation(problem, "hermite", nodes)
        midpoints = (result.t[:-1] + result.t[1:]) / 2
        q, _, qdd, _ = result(midpoints)
        q_exact, _, qdd_exact = oscillator_exact(midpoints, q0, v0, **problem.model.parameters)
        errors.append((np.max(np.abs(q[0] - q_exact)), np.max(np.abs(qdd[0] - qdd_exact))))
    return tuple(float(np.log2(a / b)) for a, b in zip(*errors))


@exercise(
    "07.2",
    "the three boundaries of Hermite's stability in omega h, in increasing order",
    "bisect on 'amplification <= 1' between a stable and an unstable omega h; there are three sign changes below 8.",
    atol=1e-4,
)
def _ex_07_2():
    from .stability import is_stable

    boundaries, previous = [], None
    for value in np.arange(0.25, 8.0, 0.25):
        state = is_stable("hermite", value)
        if previous is not None and state != previous[1]:
            lower, upper = previous[0], value
            while upper - lower > 1e-5:
                middle = (lower + upper) / 2
                lower, upper = (middle, upper) if is_stable("hermite", middle) == previous[1] else (lower, middle)
            boundaries.append(float((lower + upper) / 2))
        previous = (value, state)
    return tuple(boundaries)


@exercise(
    "07.3",
    "the Spline step limit (s) of the suspension's starting design",
    "the limit in omega h over the highest natural frequency, from scipy.linalg.eigh(K, M).",
    rtol=1e-3,
)
def _ex_07_3():
    import scipy.linalg

    from .models.suspension import Suspension
    from .stability import step_limit

    model = Suspension()
    p = model.parameters
    omega_max = np.sqrt(np.max(scipy.linalg.eigh(model.stiffness_matrix(p), model.mass_matrix(p), eigvals_only=True)))
    return step_limit("spline", samples=np.arange(0.25, 5.0, 0.25), tolerance=1e-6) / omega_max


@exercise(
    "07.4",
    "the optimal cost (N) of the nested formulation with beta = 1/6 inside, 101 nodes",
    "compare with the simultaneous formulation whose nodal values satisfy Newmark's relations with "
    "beta = 1/6 (section 5).",
    rtol=1e-5,
)
def _ex_07_4():
    return _isolator_solution("spline", 101).cost


# -- 08 sparsity and solvers -----------------------------------------------------------------------
@exercise(
    "08.1",
    "trust-constr's cost with gtol=1e-10 relative to IPOPT's, minus one (TR, 51 nodes, the lesson's start)",
    "pass gtol through dl.solve(..., 'scipy', 'trust-constr', gtol=1e-10); the gap shrinks but stays positive.",
    rtol=0.2,
)
def _ex_08_1():
    from . import api
    from .examples.oscillator import isolator_problem

    problem = isolator_problem()
    start = api.simulate(problem, problem.design_start(), rtol=1e-8, atol=1e-10)
    ipopt = api.solve(problem, "tr", 51, "casadi", "ipopt", initial_guess=start)
    tight = api.solve(problem, "tr", 51, "scipy", "trust-constr", initial_guess=start, gtol=1e-10)
    return tight.cost / ipopt.cost - 1


def _suspension_nlp(formulation: str, nodes: int):
    from .api import transcribe
    from .examples.suspension import suspension_problem
    from .nlp import NLP

    transcription = transcribe(suspension_problem(), formulation, nodes)
    z = np.ones(transcription.layout.size)
    design = transcription.layout.blocks["design"]
    z[design.slice] = transcription.problem.design_start()
    return NLP(transcription, z, scaling=False)


@exercise(
    "08.2",
    "the number of Jacobian colours of the suspension's CD transcription at 41 nodes",
    "the widest row is a lower bound; greedy_colouring(nlp.jac_pattern) gives the library's count.",
)
def _ex_08_2():
    return int(_suspension_nlp("cd", 41).numeric().jacobian_unscaled.n_colours)


@exercise(
    "08.3",
    "the number of nonzeros of the full (symmetric) pattern of the Lagrangian Hessian "
    "(NLP.hess_pattern plus its transpose) of the suspension with CD on 11 points",
    "count the blocks of (q, qd, design) that a nonlinear term couples; a linear term adds nothing.",
)
def _ex_08_3():
    import scipy.sparse as sp

    pattern = sp.csr_matrix(_suspension_nlp("cd", 11).hess_pattern, dtype=bool)
    return int((pattern + pattern.T).nnz)


# -- 09 suspension design --------------------------------------------------------------------------
@cache
def _suspension_start():
    from .examples.suspension import starting_design, suspension_problem

    problem = suspension_problem()
    return problem, starting_design(problem)


@exercise(
    "09.1",
    "(seat sag, front sag, rear sag) of the starting design, m",
    "each sag is a static load over a spring stiffness; model.static_sag(design) measures them.",
    rtol=1e-6,
)
def _ex_09_1():
    problem, design = _suspension_start()
    return tuple(float(value) for value in problem.model.static_sag(design))


@exercise(
    "09.2",
    "the highest undamped natural frequency (Hz) of the starting design",
    "scipy.linalg.eigh(K, M) gives omega^2; f = omega / (2 pi).",
    rtol=1e-4,
)
def _ex_09_2():
    import scipy.linalg

    problem, design = _suspension_start()
    model = problem.model
    omega2 = scipy.linalg.eigh(model.stiffness_matrix(design), model.mass_matrix(), eigvals_only=True)
    return float(np.sqrt(np.max(omega2)) / (2 * np.pi))


@exercise(
    "09.3",
    "the peak seat acceleration on the 0.03 m bump divided by that on the benchmark's bump (any design)",
    "the model is linear and starts at rest: how do the responses scale with the road?",
    rtol=1e-4,
)
def _ex_09_3():
    from .examples.suspension import suspension_problem
    from .results import check_design

    problem, design = _suspension_start()
    vector = [design[name] for name in problem.design_names]
    return check_design(suspension_problem(h=0.03), vector).peak / check_design(problem, vector).peak


# -- 10 arm ----------------------------------------------------------------------------------------
@cache
def _arm_solution(load_mass: float = 2.0, duration: float = 1.0):
    from . import api
    from .examples.arm import initial_guess, lifting_problem

    problem = lifting_problem(load_mass=load_mass, duration=duration)
    options = {"accelerations": "variables"}
    nodes = grid(full=21, fast=11)
    if (load_mass, duration) == (2.0, 1.0):
        return api.solve(problem, "tr", nodes, initial_guess=initial_guess(problem), formulation_options=options)
    base = _arm_solution()
    if duration != 1.0:
        from .guesses import time_scaled_guess

        start = time_scaled_guess(base, problem)
    else:
        start = base
    return api.solve(problem, "tr", nodes, initial_guess=start, formulation_options=options)


@exercise(
    "10.1",
    "the name of the joint (arm.coordinate_names) with the smallest diagonal entry of M at the "
    "lift's initial posture, 2 kg load",
    "which segment turns about its own long axis, with the load on it?",
)
def _ex_10_1():
    from .examples.arm import lifting_problem
    from .models.arm import mass_matrix

    problem = lifting_problem()
    q0 = np.asarray(problem.initial_state[0], dtype=float)
    return problem.model.coordinate_names[int(np.argmin(np.diag(mass_matrix(q0, 2.0))))]


@exercise(
    "10.2",
    "the effort of the 4 kg lift divided by that of the 2 kg lift (TR, the lesson's grid)",
    "warm start the 4 kg solve from the 2 kg optimum; the effort is quadratic in the torques.",
    rtol=0.01,
)
def _ex_10_2():
    return _arm_solution(4.0).cost / _arm_solution().cost


@exercise(
    "10.3",
    "True if the effort of the 1.5 s lift is below that of the 1 s lift, else False",
    "an integral over a longer time of a smaller integrand: compute both efforts.",
)
def _ex_10_3():
    return bool(_arm_solution(2.0, 1.5).cost < _arm_solution().cost)


# -- 11 gait ---------------------------------------------------------------------------------------
@cache
def _gait_solution(formulation: str = "hs"):
    from . import api
    from .examples.gait import initial_guess, step_problem

    problem = step_problem()
    return api.solve(
        problem,
        formulation,
        grid(81, 51),
        initial_guess=initial_guess(problem),
        formulation_options={"accelerations": "variables"},
    )


@exercise(
    "11.1",
    "the fraction of the kinetic energy lost at the heel strike of the lesson's optimum",
    "kinetic energy = total energy minus that at rest, before (old stance foot) and after (new stance foot).",
    rtol=1e-3,
)
def _ex_11_1():
    solution = _gait_solution()
    model = solution.problem.model
    qT, qdT = solution.q[:, -1:], solution.qd[:, -1:]
    q_next, qd_next, _ = (np.asarray(v) for v in model.heel_strike(qT, qdT))

    def kinetic(q, qd):
        return model.total_energy(q, qd)[0] - model.total_energy(q, 0 * qd)[0]

    return float(1 - kinetic(q_next, qd_next) / kinetic(qT, qdT))


@exercise(
    "11.2",
    "the re-simulated landing error (cm) of the TR step on the lesson's grid",
    "examples.gait.resimulation_check(solution)['landing_distance'] is in metres.",
    rtol=0.05,
)
def _ex_11_2():
    from .examples.gait import resimulation_check

    return 100 * resimulation_check(_gait_solution("tr"))["landing_distance"]


@exercise(
    "11.3",
    "the Froude number v^2 / (g L) of walking at 1.6 m/s, L the leg length (shank + thigh)",
    "the model's parameters hold l_leg, l_thigh and g.",
    rtol=1e-3,
)
def _ex_11_3():
    from .examples.gait import step_problem

    p = step_problem().model.parameters
    return 1.6**2 / (p["g"] * (p["l_leg"] + p["l_thigh"]))


# -- 12 evaluation of the formulations -------------------------------------------------------------
@exercise(
    "12.1",
    "(variables, free variables) of HS with accelerations as variables on the walker at twice the lesson's intervals",
    "predicted_sizes of the lesson, with N' = 2N: free = variables - equalities.",
)
def _ex_12_1():
    from .api import transcribe
    from .examples.gait import step_problem

    nodes = 2 * (grid(full=81, fast=41) - 1) + 1
    transcription = transcribe(step_problem(), "hs", nodes, accelerations="variables")
    lower, upper = transcription.constraint_bounds()
    size = transcription.layout.size
    return (size, size - int(np.sum(lower == upper)))


@exercise(
    "12.2",
    "True if TR from the knee bump 0 rad reaches the optimum of the default start "
    "(examples.gait.CLEARANCE_KNEE; cost within 1e-6) on the lesson's grid, else False",
    "solve with initial_guess(problem, clearance_knee=0.0) and compare the costs; the grid matters.",
)
def _ex_12_2():
    from . import api
    from .examples.gait import CLEARANCE_KNEE, initial_guess, step_problem

    problem = step_problem()
    nodes = grid(full=81, fast=41)

    def cost(bump):
        return api.solve(
            problem,
            "tr",
            nodes,
            initial_guess=initial_guess(problem, clearance_knee=bump),
            formulation_options={"accelerations": "variables"},
        ).cost

    return bool(abs(cost(0.0) / cost(CLEARANCE_KNEE) - 1) < 1e-6)


@exercise(
    "12.3",
    "(variables, equality rows, inequality rows) of CD on the suspension at the default grid",
    "two small grids give the affine law; extrapolate to DEFAULT_NODES.",
)
def _ex_12_3():
    from .api import transcribe
    from .examples.suspension import DEFAULT_NODES, suspension_problem

    transcription = transcribe(suspension_problem(), "cd", DEFAULT_NODES)
    lower, upper = transcription.constraint_bounds()
    return (transcription.layout.size, int(np.sum(lower == upper)), int(np.sum(lower != upper)))


# lesson 13 (parameter studies): its exercises are registered by a module of their own
from . import exercises_studies  # noqa: E402, F401
