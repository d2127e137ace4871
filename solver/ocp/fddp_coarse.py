"""Coarse-to-fine start of a Box-FDDP walk: the same motion at 4x and then 2x the time step.

Box-FDDP's iterations on the walk are many whatever the knot count (the full-step rollout of
the reference guess diverges around the first lift-off; docs/ocp.md, "The fddp walk on a
loaded host"): 76 on the walk at 0.2 s, 84 at 0.1 s, 51 at 0.05 s. An iteration costs in
proportion to the knots, so the walk is solved at 4 x its time step (a quarter of the
knots) from the reference-posture guess, that solution refined (interpolated) to 2 x, solved
there, refined again, and the fine problem solved from it: on the default walk 76 + 23 + 11
iterations, 7,636 knot-iterations against 9,384 from the reference guess alone (-19 %;
docs/ocp.md, "Coarse-to-fine").

A coarse problem is the same motion sampled every ``factor`` knots: the same phases and
targets, each phase's knots divided by ``factor``, its swing reference sampled at the coarse
node times (the reference is a function of the phase fraction, so these are its values
there), its running costs weighted by the coarse time step (the stage factory scales them by
dt). Its contacts' Baumgarte gains are divided by factor^2 (position) and factor (velocity):
Kp dt^2 and Kd dt stay as they are, so the contact error's semi-implicit Euler loop
(docs/ocp.md, "Backend fddp") keeps the fine step's spectral radius, 0.64, where the fine
gains would give 4.8 at 0.1 s and 19 at 0.2 s (unstable).
Only the fine problem's solution is returned; the coarse ones are guesses.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.ocp.params import MIN_KNOTS_PER_PHASE
from solver.ocp.problem import Problem

# Coarse levels, coarsest first: the time step's multiples solved before the fine problem.
COARSE_FACTORS = (4, 2)
# The motions solved coarse-to-fine: sit and stand converge in 3 iterations from the
# reference guess, which a coarse level cannot beat.
COARSE_KINDS = ("walk",)


def coarse_factors(problem: Problem) -> tuple[int, ...]:
    """The levels of ``COARSE_FACTORS`` this problem allows: every phase's knots divisible
    by the factor and at least MIN_KNOTS_PER_PHASE at it; () for motions not in
    COARSE_KINDS."""
    if problem.kind not in COARSE_KINDS:
        return ()
    return tuple(
        factor
        for factor in COARSE_FACTORS
        if all(
            phase.spec.knots % factor == 0 and phase.spec.knots // factor >= MIN_KNOTS_PER_PHASE
            for phase in problem.phases
        )
    )


def coarse_problem(problem: Problem, factor: int) -> Problem:
    """The motion at ``factor`` times its time step (see the module's docstring).

    The coarse time step lies above the parameters' MAX_TIME_STEP_S (a bound on a plan's
    resolution, which a guess does not need), so it is set on a copy of the validated
    parameters rather than validated again.
    """
    params = copy.copy(problem.params)
    object.__setattr__(params, "time_step_s", problem.time_step_s * factor)
    phases = tuple(
        replace(
            phase,
            spec=replace(phase.spec, knots=phase.spec.knots // factor),
            swing_reference_m=(
                None
                if phase.swing_reference_m is None
                else phase.swing_reference_m[factor - 1 :: factor].copy()
            ),
        )
        for phase in problem.phases
    )
    return replace(problem, params=params, phases=phases)


def refine(
    problem: Problem,
    xs: Sequence[NDArray[np.float64]],
    us: Sequence[NDArray[np.float64]],
    ratio: int,
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """A coarse solution (xs, us) on a grid ``ratio`` times finer: the states interpolated
    between coarse nodes (q on the configuration manifold, v linearly), each control held
    over its coarse interval."""
    model = problem.exo.model
    nq = model.nq
    fine_xs: list[NDArray[np.float64]] = []
    fine_us: list[NDArray[np.float64]] = []
    for k, u in enumerate(us):
        start, end = np.asarray(xs[k]), np.asarray(xs[k + 1])
        for j in range(ratio):
            s = j / ratio
            q = pin.interpolate(model, start[:nq], end[:nq], s)
            fine_xs.append(np.concatenate([q, (1.0 - s) * start[nq:] + s * end[nq:]]))
            fine_us.append(np.array(u, dtype=np.float64))
    fine_xs.append(np.array(xs[-1], dtype=np.float64))
    return fine_xs, fine_us
