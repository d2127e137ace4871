"""Crocoddyl Box-FDDP backend (the paper's solver, Sec. III-B): how a motion is solved.

The models are :mod:`solver.ocp.fddp_models`'s; this module chooses the start (a caller's
guess, a solved neighbour from a library, or the cold chain: coarse-to-fine for a walk, the
reference posture otherwise, then the harness restart), holds the budgets and turns the
solution into a :class:`~solver.trajectory.Trajectory`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import crocoddyl
import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from solver.native.heap import heap_kept
from solver.ocp.assemble import assemble_trajectory, check_finite
from solver.ocp.fddp_coarse import coarse_factors, coarse_problem, refine
from solver.ocp.fddp_guess import Guess, checked_guess, reference_start
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.fddp_models import CONTACT_GAINS, build_shooting_problem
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
from solver.ocp.stages import Stage
from solver.trajectory import Trajectory

# a coarse level of the walk may take at most this share of the solve's iteration budget
# (the default walk's 4 x level takes 76 of 200; a 0.2 m step's 175 would leave the fine
# solve nothing); a chain that fails falls back to the reference solve with a budget of its own
COARSE_LEVEL_SHARE = 0.5
# a solve from a library's neighbour may take at most this share of the budget: the cold
# chain costs the default walk 7,636 knot-iterations, about 41 fine iterations, so a warm
# solve past 50 costs more than it saves; one that fails falls back to the cold chain with
# the budgets it has without a library
NEIGHBOUR_SHARE = 0.25
# the same from another wearer's solve (SolvedMotion.related), whose torques fit less well:
# eight near wearers took 8-18 iterations from it (docs/ocp.md, "A stored walk of another
# wearer as the start"), so 20 bound what a poor one costs before the cold chain
RELATED_SHARE = 0.1
# Box-FDDP's initial regularisation from another wearer's solve: its torques are the far
# part of the start, and 0.1 (NEAR_START_REG) let one of three near wearers run out of its
# budget where 1e-3 took 11-13 iterations on all three (docs/ocp.md)
RELATED_START_REG = 1e-3
NEIGHBOUR = "solved neighbour"
RELATED = "another wearer's solve"
# Box-FDDP's initial regularisation from a start near the solution, a library's neighbour
# or the refined coarse solution of the fine level (None: Crocoddyl's 1e-9): 0.1 took 41
# iterations from the five neighbours of docs/ocp.md against 47 at 1e-9 and 43 at 1e-2, and
# since the drives' armature the default walk's fine level 10 instead of 15 (docs/ocp.md,
# "The drives' inertia")
NEAR_START_REG: float | None = 0.1
# A coarse level stops once Box-FDDP expects less than this decrease of its cost (the fine
# solve: STOP_THRESHOLD, 1e-3). A coarse solution is only the next level's start, and its
# last iterations move the cost by less than the refinement does (the default walk's 4 x level
# spent iterations 10-28 on 608 -> 582, then the 2 x level opened at 734): 0.1 takes seven
# walks (four without a wearer, three with one and support) from 27,452 to 25,360
# knot-iterations (-7.6 %), each fine cost within 4e-4 of before (docs/ocp.md, "The coarse
# levels' stop")
COARSE_STOP_THRESHOLD = 0.1

logger = logging.getLogger(__name__)


def set_knot_threads(shooting: crocoddyl.ShootingProblem, threads: int) -> None:
    """Run ``shooting``'s per-knot calc and calcDiff on ``threads`` threads.

    Crocoddyl cannot call Python from its OpenMP threads: once a model written in Python
    (the harness's actuation) has made its data, multithreading is off for the whole
    process. Every problem built after that starts at one thread (before, at Crocoddyl's
    build default, 2 here), and the setter then prints a warning on stderr whatever it is
    given (and keeps one thread). So the count is set only where it differs: one thread
    asked for is set silently in every order, more than one then warns and stays at one.
    """
    if shooting.nthreads != threads:
        shooting.nthreads = threads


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
    2 x its time step, the first level from the reference-posture guess, with the torques
    that balance the harness's force too when the motion has body-weight support, each
    further level from the previous one's solution, then the fine problem from the last); if
    that does not converge, or for the other motions, the solve starts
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
    ``NEIGHBOUR_SHARE`` of ``max_iterations``; without a compatible one, the nearest related
    one (another wearer's, its torques scaled) at most ``RELATED_SHARE``; if that does not
    converge (or the library holds none, or it cannot be moved: logged), the solve goes on
    as without a library, with its budgets (progress rebased as above).

    threads: OpenMP threads of the solve, Crocoddyl's per-knot calc and Eigen's matrix
    products alike; 1 by default, since our machines are shared 2-core hosts on which a
    second thread mostly waits. Eigen parallelises every product above about 50^3 flops (our
    52 x 52 backward-pass products, not Talos's 36 x 36) over OpenMP's default thread count,
    whatever ``shooting.nthreads`` says: on a loaded host that made one walk 89 s instead of
    10 s (docs/ocp.md, "Benchmark"), so the OpenMP runtime is held to ``threads`` here.
    """
    with threadpool_limits(limits=threads, user_api="openmp"), heap_kept():
        begin, begin_cpu = time.perf_counter(), time.process_time()
        shooting, problem_stages = build_shooting_problem(problem)
        set_knot_threads(shooting, threads)
        build = (time.perf_counter() - begin, time.process_time() - begin_cpu)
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
    return FddpSolution(stage.solver, shooting, problem_stages, tuple(stages_run), build)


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
    (:mod:`solver.ocp.fddp_transfer`), at most ``NEIGHBOUR_SHARE`` of the budget; without a
    compatible one, from the nearest related one (another wearer's) at most
    ``RELATED_SHARE``; None if the library holds neither or it cannot be moved (logged). The
    stage's times include the move."""
    solved, guess, share, reg = library.nearest(problem), NEIGHBOUR, NEIGHBOUR_SHARE, NEAR_START_REG
    if solved is None:
        solved, guess, share = library.nearest_related(problem), RELATED, RELATED_SHARE
        reg = RELATED_START_REG
    if solved is None:
        return None
    begin, begin_cpu = time.perf_counter(), time.process_time()
    try:
        start = transfer(problem, solved)
    except (TransferFailed, ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        # a cache must not fail a solve: the cold chain runs as without a library
        logger.warning("warm start from a solved neighbour skipped: %s", error)
        return None
    setup_s, setup_cpu_s = time.perf_counter() - begin, time.process_time() - begin_cpu
    budget = max(1, int(share * max_iterations))
    callback.done = callback.calls
    stage = solve_stage(shooting, callback, start, budget, guess, init_reg=reg)
    stage.add_setup(setup_s, setup_cpu_s)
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
    support = float(problem.params.body_weight_support)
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
        set_knot_threads(coarse_shooting, threads)
        if start is None:
            # with support, Crocoddyl's torques leave the harness's force unbalanced: before
            # the drives' armature the 4 x level of the 1.60 m / 50 kg walk at 0.3 stalled
            # there and the chain fell back to 114 fine iterations; with it that level still
            # takes 46 iterations instead of 14 for a 1.95 m / 110 kg one-step walk at 0.6,
            # each solved to the fine stop threshold (docs/ocp.md, "Walks with body-weight
            # support")
            start = reference_start(
                coarse, coarse_shooting, coarse_stages, harness_statics=support > 0.0
            )
        else:
            start = refine(coarse, *start, previous // factor)
        setup_s, setup_cpu_s = time.perf_counter() - begin, time.process_time() - begin_cpu
        callback.done = callback.calls
        stage = solve_stage(
            coarse_shooting,
            callback,
            start,
            remaining,
            f"coarse, {factor} x the time step",
            stop_threshold=COARSE_STOP_THRESHOLD,
        )
        stage.add_setup(setup_s, setup_cpu_s)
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
    stage = solve_stage(
        shooting, callback, start, remaining, "coarse-to-fine", init_reg=NEAR_START_REG
    )
    stage.add_setup(setup_s, setup_cpu_s)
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
            # the part of solve_time_s / solve_cpu_s that built shooting problems and starts
            "setup_time_s": solution.setup_time_s,
            "setup_cpu_s": solution.setup_cpu_s,
            "start": start_of(solution),
            **_stages_extra(solution),
        },
    )
    check_finite(trajectory, "fddp")
    return trajectory


def start_of(solution: FddpSolution) -> str:
    """Where the solve that gave the solution started: "solved neighbour" or "another
    wearer's solve" for a warm start, else the cold chain's first stage (a neighbour that
    did not converge is not the start of the result)."""
    warm = (NEIGHBOUR, RELATED)
    if solution.stages[-1].guess in warm:
        return solution.stages[-1].guess
    return next(stage.guess for stage in solution.stages if stage.guess not in warm)


def _stages_extra(solution: FddpSolution) -> dict[str, list[dict]]:
    """``{"stages": [...]}`` when the solve restarted, nothing for one stage (so a one-stage
    trajectory's stats are as before)."""
    if len(solution.stages) == 1:
        return {}
    return {"stages": [stage.to_dict() for stage in solution.stages]}


class FddpSolution:
    """A finished Box-FDDP solve: states, controls and per-interval contact wrenches of its
    last stage; iterations, wall time and process CPU time [s] summed over its stages and
    the build of the motion's own shooting problem (``build_s``, given: wall and CPU time
    [s]; a coarse stage's times hold its own level's build), and ``setup_time_s`` /
    ``setup_cpu_s``, the part of them that built problems and starts rather than iterated.
    One thread: on a loaded host the CPU time is what the solve costs, the wall time also
    what the other processes took."""

    def __init__(
        self,
        solver: crocoddyl.SolverBoxFDDP,
        shooting: crocoddyl.ShootingProblem,
        problem_stages: tuple[Stage, ...],
        stages: tuple[FddpStage, ...],
        build_s: tuple[float, float] = (0.0, 0.0),
    ):
        self.xs = np.array(solver.xs)
        self.us = np.array(solver.us)
        self.cost = float(solver.cost)
        self.stages = stages
        self.iterations = sum(stage.iterations for stage in stages)
        # iterations times knots over the stages (a coarse level's iterations cost less)
        self.knot_iterations = sum(stage.iterations * stage.knots for stage in stages)
        self.converged = stages[-1].converged
        self.solve_time_s = build_s[0] + sum(stage.solve_time_s for stage in stages)
        # load-independent
        self.solve_cpu_s = build_s[1] + sum(stage.solve_cpu_s for stage in stages)
        # of which building problems and starts, not Box-FDDP: the fine build and the stages'
        self.setup_time_s = build_s[0] + sum(stage.setup_time_s for stage in stages)
        self.setup_cpu_s = build_s[1] + sum(stage.setup_cpu_s for stage in stages)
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
