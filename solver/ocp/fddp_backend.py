"""Crocoddyl Box-FDDP backend (the paper's solver, Sec. III-B).

Each stage becomes an Euler-integrated contact forward-dynamics action model (eq. (5), 6D
sole contacts, Baumgarte velocity gain ``CONTACT_GAINS``); the torque boxes are the model's
effort limits (Box-FDDP); joint ranges and velocities, the friction/CoP cone and the CoM box
of a static swing are quadratic barriers, since DDP takes no hard state constraints.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import crocoddyl
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from solver.model import ExoModel
from solver.model.harness import Harness
from solver.ocp.assemble import assemble_trajectory, check_finite
from solver.ocp.costs import FINAL_SPEED_BOUND, Term
from solver.ocp.fddp_coarse import coarse_factors, coarse_problem, refine
from solver.ocp.fddp_guess import Guess, checked_guess, reference_start
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.fddp_run import (
    GAP_TOLERANCE,
    FddpStage,
    ProgressCallback,
    max_gap,
    solve_stage,
)
from solver.ocp.fddp_transfer import TransferFailed, transfer
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import Stage, sole_placements, stages, terminal_terms
from solver.ocp.targets import RANGE_MARGIN
from solver.trajectory import Trajectory

CONTACT_GAINS = np.array([400.0, 25.0])  # Baumgarte (position [1/s^2], velocity [1/s])
# a coarse level of the walk may take at most this share of the solve's iteration budget
# (the default walk's 4 x level takes 76 of 200; a 0.2 m step's 175 would leave the fine
# solve nothing); a chain that fails falls back to the reference solve with a budget of its own
COARSE_LEVEL_SHARE = 0.5
# a solve from a library's neighbour may take at most this share of the budget: the cold
# chain costs the default walk 7,636 knot-iterations, about 41 fine iterations, so a warm
# solve past 50 costs more than it saves; one that fails falls back to the cold chain with
# the budgets it has without a library
NEIGHBOUR_SHARE = 0.25
# Box-FDDP's initial regularisation from a neighbour (None: Crocoddyl's 1e-9); 0.1 took 41
# iterations from the five neighbours of docs/ocp.md against 47 at 1e-9 and 43 at 1e-2
NEIGHBOUR_START_REG: float | None = 0.1

logger = logging.getLogger(__name__)


UNBOUNDED = 1e5  # stand-in for an infinite barrier bound
BARRIER_RANGE_MARGIN = RANGE_MARGIN / 4  # fraction of a joint range kept off by the barrier
VELOCITY_SHRINK = 0.95  # fraction of the velocity limit the barrier allows
CONE_FACETS = 4
# The barriers are soft: each is set this far inside the limit the validation checks, so the
# little a barrier bends stays within the limit (docs/ocp.md, "Margins").
COP_INSET_M = 0.006  # beyond the CoP margin
FRICTION_INSET = 0.9  # of the friction share
FORCE_INSET_N = 3.0  # above a normal-force lower bound, below a ramp's upper bound
FLOOR_CLEARANCE_M = 5e-4  # a swinging sole's frame stays this far above the floor


class HarnessActuation(crocoddyl.ActuationModelAbstract):
    """Floating-base actuation plus the harness's generalised force (body-weight support).

    tau = [0_6; u] + tau_h(q), tau_h = sum_i J_i(q)^T f_i (:mod:`solver.model.harness`):
    the support is a known external force, and Crocoddyl's contact dynamics take the
    generalised force from the actuation model, so it enters eq. (5) here. tau_h and its
    derivative are Pinocchio's generalised gravity (and its derivatives) of the harness's
    point-mass model (``Harness.point_mass_model``).
    """

    def __init__(self, state: crocoddyl.StateMultibody, exo: ExoModel, harness: Harness):
        super().__init__(state, state.nv - 6)
        self.model = harness.point_mass_model(exo)
        self.data = self.model.createData()
        self.nq, self.nv = state.nq, state.nv
        self.selection = np.vstack([np.zeros((6, self.nu)), np.eye(self.nu)])

    def _force(self, x: NDArray) -> NDArray:
        return pin.computeGeneralizedGravity(self.model, self.data, x[: self.nq])

    def calc(self, data, x, u=None) -> None:
        tau = self._force(x).copy()
        if u is not None:
            tau[6:] += u
        data.tau[:] = tau

    def calcDiff(self, data, x, u=None) -> None:
        dtau_dx = np.zeros((self.nv, 2 * self.nv))
        dtau_dx[:, : self.nv] = pin.computeGeneralizedGravityDerivatives(
            self.model, self.data, x[: self.nq]
        )
        data.dtau_dx[:, :] = dtau_dx
        data.dtau_du[:, :] = self.selection

    def commands(self, data, x, tau) -> None:
        data.u[:] = tau[6:] - self._force(x)[6:]

    def torqueTransform(self, data, x, u) -> None:
        data.Mtau[:, :] = self.selection.T


class _Builder:
    """Turns stages and terms into Crocoddyl models for one problem."""

    def __init__(self, problem: Problem, contact_gains: NDArray = CONTACT_GAINS):
        self.problem = problem
        self.contact_gains = contact_gains
        self.exo = problem.exo
        self.state = crocoddyl.StateMultibody(problem.exo.model)
        support = float(problem.params.body_weight_support)
        self.actuation = (
            HarnessActuation(self.state, problem.exo, Harness.of(problem.exo, support))
            if support > 0.0
            else crocoddyl.ActuationModelFloatingBase(self.state)
        )
        self.nu = self.actuation.nu

    def residual(self, term: Term) -> crocoddyl.ResidualModelAbstract:
        state, nu = self.state, self.nu
        if term.kind == "com":
            return crocoddyl.ResidualModelCoMPosition(state, term.target, nu)
        if term.kind == "torque":
            return crocoddyl.ResidualModelControl(state, nu)
        if term.kind == "state":
            return crocoddyl.ResidualModelState(state, term.target, nu)
        frame_id = self.exo.frame_id(term.frame)
        if term.kind == "foot_translation":
            return crocoddyl.ResidualModelFrameTranslation(state, frame_id, term.target, nu)
        if term.kind == "foot_placement":
            return crocoddyl.ResidualModelFramePlacement(state, frame_id, term.target, nu)
        return crocoddyl.ResidualModelFrameVelocity(
            state, frame_id, pin.Motion(term.target), pin.LOCAL_WORLD_ALIGNED, nu
        )

    def cost(self, term: Term) -> crocoddyl.CostModelResidual:
        if term.scale is not None:
            activation = crocoddyl.ActivationModelWeightedQuad(term.scale)
            return crocoddyl.CostModelResidual(self.state, activation, self.residual(term))
        return crocoddyl.CostModelResidual(self.state, self.residual(term))

    def barrier(
        self, residual: crocoddyl.ResidualModelAbstract, lower: NDArray, upper: NDArray
    ) -> crocoddyl.CostModelResidual:
        bounds = crocoddyl.ActivationBounds(lower, upper)
        activation = crocoddyl.ActivationModelQuadraticBarrier(bounds)
        return crocoddyl.CostModelResidual(self.state, activation, residual)

    def limit_barrier(self) -> crocoddyl.CostModelResidual:
        """Joint ranges (Table II, shrunk) and velocity limits on x (-) neutral."""
        model = self.exo.model
        nv = model.nv
        span = model.upperPositionLimit[7:] - model.lowerPositionLimit[7:]
        lower = np.concatenate(
            [
                np.full(6, -UNBOUNDED),
                model.lowerPositionLimit[7:] + BARRIER_RANGE_MARGIN * span,
                np.full(6, -UNBOUNDED),
                -VELOCITY_SHRINK * model.velocityLimit[6:],
            ]
        )
        upper = np.concatenate(
            [
                np.full(6, UNBOUNDED),
                model.upperPositionLimit[7:] - BARRIER_RANGE_MARGIN * span,
                np.full(6, UNBOUNDED),
                VELOCITY_SHRINK * model.velocityLimit[6:],
            ]
        )
        reference = np.concatenate([pin.neutral(model), np.zeros(nv)])
        return self.barrier(
            crocoddyl.ResidualModelState(self.state, reference, self.nu), lower, upper
        )

    def final_speed_barrier(self) -> crocoddyl.CostModelResidual:
        """Every speed of the last node within FINAL_SPEED_BOUND [m/s, rad/s] (base included,
        as the validation's final-speed check); positions free."""
        nv = self.exo.model.nv
        bound = np.concatenate([np.full(nv, UNBOUNDED), np.full(nv, FINAL_SPEED_BOUND)])
        reference = np.concatenate([pin.neutral(self.exo.model), np.zeros(nv)])
        return self.barrier(
            crocoddyl.ResidualModelState(self.state, reference, self.nu), -bound, bound
        )

    def wrench_cone(self, frame: str, force_n: tuple[float, float]) -> crocoddyl.CostModelResidual:
        """Friction pyramid (friction_share of mu), CoP box (cop_margin_m from every edge)
        and normal-force bounds ``force_n`` [N] of one contact, each with its inset."""
        dims = self.exo.description.dimensions
        params = self.problem.params
        inset = 2.0 * (params.cop_margin_m + COP_INSET_M)
        box = np.array([dims.sole_length_m - inset, dims.sole_width_m - inset])
        mu = FRICTION_INSET * params.friction_share * params.friction_coefficient
        lower, upper = force_n
        upper = max(upper - FORCE_INSET_N, lower + FORCE_INSET_N) if np.isfinite(upper) else upper
        cone = crocoddyl.WrenchCone(
            np.eye(3), mu, box, CONE_FACETS, True, lower + FORCE_INSET_N, min(upper, UNBOUNDED)
        )
        residual = crocoddyl.ResidualModelContactWrenchCone(
            self.state, self.exo.frame_id(frame), cone, self.nu, True
        )
        return self.barrier(residual, cone.lb, cone.ub)

    def wrench_regularisation(self, frame: str, reference: NDArray) -> crocoddyl.CostModelResidual:
        """Load-split cost: the contact wrench (world-aligned at the sole centre, as the
        LOCAL_WORLD_ALIGNED contact expresses it) against its static reference."""
        residual = crocoddyl.ResidualModelContactForce(
            self.state, self.exo.frame_id(frame), pin.Force(reference), 6, self.nu, True
        )
        activation = crocoddyl.ActivationModelWeightedQuad(
            self.problem.weights.contact_wrench_scale()
        )
        return crocoddyl.CostModelResidual(self.state, activation, residual)

    def floor_clearance(self, frame: str) -> crocoddyl.CostModelResidual:
        """A swinging sole's frame above the floor (z >= FLOOR_CLEARANCE_M)."""
        residual = crocoddyl.ResidualModelFrameTranslation(
            self.state, self.exo.frame_id(frame), np.zeros(3), self.nu
        )
        lower = np.array([-UNBOUNDED, -UNBOUNDED, FLOOR_CLEARANCE_M])
        return self.barrier(residual, lower, np.full(3, UNBOUNDED))

    def acceleration_cost(self) -> crocoddyl.CostModelResidual:
        """0.5 |a|^2 on the generalised acceleration (base and joints)."""
        residual = crocoddyl.ResidualModelJointAcceleration(
            self.state, np.zeros(self.state.nv), self.nu
        )
        return crocoddyl.CostModelResidual(self.state, residual)

    def com_box(self, box: tuple[NDArray, NDArray]) -> crocoddyl.CostModelResidual:
        residual = crocoddyl.ResidualModelCoMPosition(self.state, np.zeros(3), self.nu)
        return self.barrier(residual, np.append(box[0], -UNBOUNDED), np.append(box[1], UNBOUNDED))

    def costs(self, terms: tuple[Term, ...], stage: Stage | None) -> crocoddyl.CostModelSum:
        costs = crocoddyl.CostModelSum(self.state, self.nu)
        for term in terms:
            costs.addCost(term.name, self.cost(term), term.weight)
        weights = self.problem.weights
        costs.addCost("limits", self.limit_barrier(), weights.limits)
        if stage is None:  # the terminal node: the motion ends at rest
            costs.addCost("final_speed", self.final_speed_barrier(), weights.limits)
        else:
            for frame in stage.contacts:
                cone = self.wrench_cone(frame, stage.normal_force_n[frame])
                costs.addCost(f"{frame}_wrench_cone", cone, weights.wrench_cone)
                regularisation = self.wrench_regularisation(frame, stage.wrench_reference[frame])
                costs.addCost(f"{frame}_load_split", regularisation, 1.0)
            for frame in BOTH_FEET:
                if frame not in stage.contacts:
                    clearance = self.floor_clearance(frame)
                    costs.addCost(f"{frame}_clearance", clearance, weights.floor_clearance)
            costs.addCost("smoothness", self.acceleration_cost(), stage.acceleration_weight)
            if stage.com_box_m is not None:
                costs.addCost("com_support", self.com_box(stage.com_box_m), weights.com_support)
        return costs

    def contacts(self, stage: Stage) -> crocoddyl.ContactModelMultiple:
        contacts = crocoddyl.ContactModelMultiple(self.state, self.nu)
        for name, placement in sole_placements(stage).items():
            model = crocoddyl.ContactModel6D(
                self.state,
                self.exo.frame_id(name),
                placement,
                pin.LOCAL_WORLD_ALIGNED,
                self.nu,
                self.contact_gains,
            )
            contacts.addContact(name, model)
        return contacts

    def action(
        self,
        stage: Stage,
        terms: tuple[Term, ...],
        dt: float,
    ) -> crocoddyl.IntegratedActionModelEuler:
        # The terminal node (dt = 0) has no control, hence no wrench-cone or CoM barrier.
        costs = self.costs(terms, stage if dt > 0.0 else None)
        dynamics = crocoddyl.DifferentialActionModelContactFwdDynamics(
            self.state, self.actuation, self.contacts(stage), costs, 0.0, True
        )
        effort = self.exo.model.effortLimit[6:]
        dynamics.u_lb, dynamics.u_ub = -effort, effort
        return crocoddyl.IntegratedActionModelEuler(dynamics, dt)

    def shooting_problem(self) -> tuple[crocoddyl.ShootingProblem, tuple[Stage, ...]]:
        problem_stages = stages(self.problem)
        dt = self.problem.time_step_s
        running = [self.action(stage, stage.terms, dt) for stage in problem_stages]
        terminal = self.action(problem_stages[-1], terminal_terms(self.problem), 0.0)
        return crocoddyl.ShootingProblem(self.problem.x0, running, terminal), problem_stages


def build_shooting_problem(
    problem: Problem, contact_gains: NDArray = CONTACT_GAINS
) -> tuple[crocoddyl.ShootingProblem, tuple[Stage, ...]]:
    """Crocoddyl shooting problem of a motion and its stages; ``contact_gains`` the
    Baumgarte gains [1/s^2, 1/s] of its contacts (a coarse level's differ)."""
    return _Builder(problem, contact_gains).shooting_problem()


def solve_fddp(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    max_iterations: int = 200,
    threads: int = 1,
    guess: Guess | None = None,
    library: SolutionLibrary | None = None,
) -> FddpSolution:
    """Solve a motion with Box-FDDP from ``guess`` or from the reference-posture guess.

    guess: a warm start (xs, us) of this problem's knots, N + 1 states and N joint torques
    [N, Nm] (e.g. another solve of the same motion); ValueError if it does not fit. Without
    it a walk is first solved coarse-to-fine (:mod:`solver.ocp.fddp_coarse`: at 4 x and
    2 x its time step, each level from the previous one's solution, then the fine problem
    from the last); if that does not converge, or for the other motions, the solve starts
    from the reference-posture guess with Crocoddyl's quasi-static torques and, if that
    does not converge and the motion has body-weight support, solves again from the same
    states with the torques that balance the harness's force too
    (:mod:`solver.ocp.fddp_guess`). Budgets of ``max_iterations``: the coarse-to-fine
    chain has one (each coarse level at most ``COARSE_LEVEL_SHARE`` of it), the reference
    solve and its harness restart another, so a chain that fails costs time but never an
    iteration of the solve as it was without it (at most twice ``max_iterations`` in all, and
    ``NEIGHBOUR_SHARE`` of it more from a ``library``).
    Progress counts on across the stages (iteration n1 + j), its fraction never falls and
    reaches 1 only at the end of the last budget (``ProgressCallback.rebase``);
    ``should_cancel`` is polled in each, and the solution's iterations and times are the
    totals (``FddpSolution.stages`` holds each stage's; ``knot_iterations`` weighs each
    stage's iterations by its knots).

    library: solved motions to start from (:mod:`solver.ocp.fddp_library`); without a
    ``guess``, the nearest compatible one (same motion, model, schedule and start) is moved
    onto this problem's soles (:mod:`solver.ocp.fddp_transfer`) and solved from, at most
    ``NEIGHBOUR_SHARE`` of ``max_iterations``; if that does not converge (or the library
    holds none, or it cannot be moved: logged), the solve goes on as without a library, with
    its budgets (progress rebased as above).

    threads: OpenMP threads of the solve, Crocoddyl's per-knot calc and Eigen's matrix
    products alike; 1 by default, since our machines are shared 2-core hosts on which a
    second thread mostly waits. Eigen parallelises every product above about 50^3 flops (our
    52 x 52 backward-pass products, not Talos's 36 x 36) over OpenMP's default thread count,
    whatever ``shooting.nthreads`` says: on a loaded host that made one walk 89 s instead of
    10 s (docs/ocp.md, "Benchmark"), so the OpenMP runtime is held to ``threads`` here.
    """
    with threadpool_limits(limits=threads, user_api="openmp"):
        shooting, problem_stages = build_shooting_problem(problem)
        shooting.nthreads = threads
        callback = ProgressCallback(on_iteration, should_cancel, max_iterations)
        stages_run: list[FddpStage] = []
        if guess is not None:
            start = checked_guess(problem, guess)
            feasible = max_gap(shooting, *start) <= GAP_TOLERANCE
            stages_run.append(
                solve_stage(shooting, callback, start, max_iterations, "guess", feasible)
            )
        else:
            neighbour = None
            if library is not None:
                neighbour = _solve_from_neighbour(
                    problem, shooting, callback, library, max_iterations
                )
            if neighbour is not None:
                stages_run.append(neighbour)
                if not neighbour.converged:  # the cold solve as without a library
                    callback.rebase(max_iterations)
            if neighbour is None or not neighbour.converged:
                stages_run.extend(
                    _solve_cold(
                        problem, shooting, problem_stages, callback, max_iterations, threads
                    )
                )
        stage = stages_run[-1]
        support = float(problem.params.body_weight_support)
        fallback = [run for run in stages_run if run.guess.startswith("reference")]
        remaining = max_iterations - sum(run.iterations for run in fallback or stages_run)
        if guess is None and not stage.converged and support > 0.0 and remaining > 0:
            callback.done = callback.calls
            start = reference_start(problem, shooting, problem_stages, harness_statics=True)
            stage = solve_stage(shooting, callback, start, remaining, "reference with harness")
            stages_run.append(stage)
    return FddpSolution(stage.solver, shooting, problem_stages, tuple(stages_run))


def _solve_cold(
    problem: Problem,
    shooting: crocoddyl.ShootingProblem,
    problem_stages: tuple[Stage, ...],
    callback: ProgressCallback,
    max_iterations: int,
    threads: int,
) -> list[FddpStage]:
    """The solve without a warm start: coarse-to-fine where the motion allows it, and from
    the reference-posture guess if that does not converge (or for the other motions)."""
    stages_run, solved = _solve_coarse_to_fine(problem, shooting, callback, max_iterations, threads)
    if not solved:
        # the solve as it was before coarse-to-fine, with a budget of its own: a chain that
        # failed never leaves a motion fewer iterations than it had
        if stages_run:
            callback.rebase(max_iterations)
        callback.done = callback.calls
        start = reference_start(problem, shooting, problem_stages, harness_statics=False)
        stages_run.append(solve_stage(shooting, callback, start, max_iterations, "reference"))
    return stages_run


def _solve_from_neighbour(
    problem: Problem,
    shooting: crocoddyl.ShootingProblem,
    callback: ProgressCallback,
    library: SolutionLibrary,
    max_iterations: int,
) -> FddpStage | None:
    """Box-FDDP from the library's nearest solution moved onto this problem's soles
    (:mod:`solver.ocp.fddp_transfer`), at most ``NEIGHBOUR_SHARE`` of the budget; None if the
    library holds no compatible solution or it cannot be moved (logged). The stage's times
    include the move."""
    solved = library.nearest(problem)
    if solved is None:
        return None
    begin, begin_cpu = time.perf_counter(), time.process_time()
    try:
        start = transfer(problem, solved)
    except TransferFailed as error:
        logger.warning("warm start from a solved neighbour skipped: %s", error)
        return None
    setup_s, setup_cpu_s = time.perf_counter() - begin, time.process_time() - begin_cpu
    budget = max(1, int(NEIGHBOUR_SHARE * max_iterations))
    callback.done = callback.calls
    stage = solve_stage(
        shooting, callback, start, budget, "solved neighbour", init_reg=NEIGHBOUR_START_REG
    )
    stage.solve_time_s += setup_s
    stage.solve_cpu_s += setup_cpu_s
    return stage


def _solve_coarse_to_fine(
    problem: Problem,
    shooting: crocoddyl.ShootingProblem,
    callback: ProgressCallback,
    max_iterations: int,
    threads: int,
) -> tuple[list[FddpStage], bool]:
    """The coarse levels of :mod:`solver.ocp.fddp_coarse` and the fine solve from their
    refined solution: the stages run, and whether the fine solve ran and converged (no fine
    stage runs if the motion has no coarse level, if one did not converge or if the budget
    ran out first).

    Each coarse stage's times include building its problem and refining the previous
    level's solution onto it (work the fine solve alone would not do); the stages share
    ``max_iterations`` and the callback's count, as the restarts of :func:`solve_fddp` do.
    """
    factors = coarse_factors(problem)
    if not factors:
        return [], False
    stages_run: list[FddpStage] = []
    start, previous = None, 1
    for factor in factors:
        # no level may take the whole budget: the fine solve must keep some
        remaining = min(
            max_iterations - sum(run.iterations for run in stages_run),
            max(1, int(COARSE_LEVEL_SHARE * max_iterations)),
        )
        if remaining <= 0:
            return stages_run, False
        begin, begin_cpu = time.perf_counter(), time.process_time()
        coarse = coarse_problem(problem, factor)
        gains = CONTACT_GAINS / np.array([factor**2, factor])
        coarse_shooting, coarse_stages = build_shooting_problem(coarse, gains)
        coarse_shooting.nthreads = threads
        if start is None:
            start = reference_start(coarse, coarse_shooting, coarse_stages, harness_statics=False)
        else:
            start = refine(coarse, *start, previous // factor)
        setup_s, setup_cpu_s = time.perf_counter() - begin, time.process_time() - begin_cpu
        callback.done = callback.calls
        stage = solve_stage(
            coarse_shooting, callback, start, remaining, f"coarse, {factor} x the time step"
        )
        stage.solve_time_s += setup_s
        stage.solve_cpu_s += setup_cpu_s
        stages_run.append(stage)
        if not stage.converged:
            return stages_run, False
        start = ([np.array(x) for x in stage.solver.xs], [np.array(u) for u in stage.solver.us])
        previous = factor
    remaining = max_iterations - sum(run.iterations for run in stages_run)
    if remaining <= 0:
        return stages_run, False
    begin, begin_cpu = time.perf_counter(), time.process_time()
    start = refine(problem, *start, previous)
    setup_s, setup_cpu_s = time.perf_counter() - begin, time.process_time() - begin_cpu
    callback.done = callback.calls
    stage = solve_stage(shooting, callback, start, remaining, "coarse-to-fine")
    stage.solve_time_s += setup_s
    stage.solve_cpu_s += setup_cpu_s
    stages_run.append(stage)
    return stages_run, stage.converged


def fddp_trajectory(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    guess: Guess | None = None,
    library: SolutionLibrary | None = None,
) -> Trajectory:
    """The Box-FDDP solution as a Trajectory, not validated (the casadi warm start needs no
    validation), from ``guess`` or ``library`` if given (see :func:`solve_fddp`); raises
    SolverFailed if it diverged, JobCancelled if asked to stop."""
    solution = solve_fddp(problem, on_iteration, should_cancel, guess=guess, library=library)
    trajectory = assemble_trajectory(
        problem,
        solution.xs,
        solution.us,
        solution.wrenches,
        backend="fddp",
        converged=solution.converged,
        iterations=solution.iterations,
        solve_time_s=solution.solve_time_s,
        cost=solution.cost,
        extra={
            "feasibility": solution.feasibility,
            "stop": solution.stop,
            "knots": problem.knots,
            "knot_iterations": solution.knot_iterations,
            "solve_cpu_s": solution.solve_cpu_s,
            "start": solution.stages[0].guess,  # "solved neighbour" for a warm start
            **_stages_extra(solution),
        },
    )
    check_finite(trajectory, "fddp")
    return trajectory


def _stages_extra(solution: FddpSolution) -> dict[str, list[dict]]:
    """``{"stages": [...]}`` when the solve restarted, nothing for one stage (so a one-stage
    trajectory's stats are as before)."""
    if len(solution.stages) == 1:
        return {}
    return {"stages": [stage.to_dict() for stage in solution.stages]}


class FddpSolution:
    """A finished Box-FDDP solve: states, controls and per-interval contact wrenches of its
    last stage; iterations, wall time and process CPU time [s] summed over its stages (one
    thread: on a loaded host the CPU time is what the solve costs, the wall time also what
    the other processes took)."""

    def __init__(
        self,
        solver: crocoddyl.SolverBoxFDDP,
        shooting: crocoddyl.ShootingProblem,
        problem_stages: tuple[Stage, ...],
        stages: tuple[FddpStage, ...],
    ):
        self.xs = np.array(solver.xs)
        self.us = np.array(solver.us)
        self.cost = float(solver.cost)
        self.stages = stages
        self.iterations = sum(stage.iterations for stage in stages)
        # iterations times knots over the stages (a coarse level's iterations cost less)
        self.knot_iterations = sum(stage.iterations * stage.knots for stage in stages)
        self.converged = stages[-1].converged
        self.solve_time_s = sum(stage.solve_time_s for stage in stages)
        self.solve_cpu_s = sum(stage.solve_cpu_s for stage in stages)  # load-independent
        self.feasibility = max(float(solver.ffeas), float(solver.hfeas))
        self.stop = float(solver.stop)
        self.wrenches = _contact_wrenches(shooting, problem_stages)


def _contact_wrenches(
    shooting: crocoddyl.ShootingProblem, problem_stages: tuple[Stage, ...]
) -> list[dict[str, NDArray]]:
    """World-aligned sole wrenches [N, Nm] of each interval from Pinocchio's lambda_c.

    Crocoddyl stacks the contacts by name; each block is the LOCAL_WORLD_ALIGNED wrench at
    the sole centre, the dual of the Jacobian used in eq. (5).
    """
    result = []
    for data, stage in zip(shooting.runningDatas, problem_stages, strict=True):
        forces = np.array(data.differential.pinocchio.lambda_c)
        names = sorted(stage.contacts)
        result.append({name: forces[6 * i : 6 * i + 6].copy() for i, name in enumerate(names)})
    return result
