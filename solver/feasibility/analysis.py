"""Feasibility of a motion for a wearer before any solve: the least support and duration.

The postures a motion must hold (its start and every phase-end reference posture of
:mod:`solver.ocp.problem`; a swing phase's with the stance sole alone) are loaded statically
(:mod:`solver.feasibility.static_load`). Each actuator force is affine in the support
fraction s, u_i(s) = a_i + b_i s, so the supports that keep every actuator within
STATIC_FORCE_SHARE of its Table I force form one interval [s_min, s_max]: the motion is
feasible with s when s lies in it, the least support is s_min rounded up to SUPPORT_STEP,
and the actuator that sets s_min is the one that binds first. docs/wearer.md has the
physics and the figures.

A single-phase motion (sit, stand) is also loaded along its own minimum-jerk reference
(:mod:`solver.feasibility.reference_load`): u = a + b s + c (T_ref / T)^2, so for the support
s the durations T that keep every actuator within DYNAMIC_FORCE_SHARE of Table I at every
instant are T >= T_min, and the least duration is T_min rounded up to DURATION_STEP_S. A
request that is statically feasible but shorter is refused naming ``duration_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.errors import Infeasible, InsufficientDuration, InsufficientSupport
from solver.feasibility.reference_load import ReferenceLoad, reference_actuator_forces
from solver.feasibility.static_load import affine_actuator_forces
from solver.hybrid import SHARED_MODEL_LOCK
from solver.model import ExoModel, actuators
from solver.model.limits import ActuatorSpec
from solver.ocp.params import (
    MAX_BODY_WEIGHT_SUPPORT,
    MAX_DURATION_S,
    MAX_KNOTS,
    MIN_DURATION_S,
    Params,
)
from solver.ocp.problem import Problem, build_problem
from solver.ocp.schedule import BOTH_FEET, knots_of

# The plan may use this share of a Table I force at rest: the rest is the motion's own
# (accelerations within the comfort bounds, a CoP kept 3 cm inside the sole, the load
# transfer's ramps), which the solved motions need on top of the static load (docs/wearer.md).
STATIC_FORCE_SHARE = 0.85
SUPPORT_STEP = 0.01  # the least support is reported rounded up to this
# Along its reference a single-phase motion may ask up to this share of a Table I force: the
# plan can lean on a limit where the reference passes it briefly (the 1.95 m / 110 kg stand
# at 0.26: 110 % at 1.5 s, and the plan then fails its final posture and replay; 101 % at
# 1.8 s, where fddp still passes; docs/wearer.md, "How fast").
DYNAMIC_FORCE_SHARE = 1.0
DURATION_STEP_S = 0.1  # the least duration is reported rounded up to this


@dataclass(frozen=True)
class Binding:
    """One actuator at one posture: its name, where, and its static force (N or Nm)."""

    actuator: ActuatorSpec
    posture: str
    force: float

    @property
    def limit(self) -> str:
        """The Table I limit as a phrase, e.g. ``right_knee_actuator force 662 N (Table I)``."""
        unit = "N" if self.actuator.kind == "linear" else "Nm"
        return f"{self.actuator.name} force {self.actuator.limit:g} {unit} (Table I)"

    @property
    def share(self) -> float:
        """|force| / Table I limit."""
        return abs(self.force) / self.actuator.limit


@dataclass(frozen=True)
class Feasibility:
    """The answer for one motion and wearer.

    support: the requested fraction; feasible: whether it and the duration suffice;
    min_body_weight_support:
    the least fraction that does (None if none up to MAX_BODY_WEIGHT_SUPPORT does);
    limiting: the limit that binds (the actuator setting the least support, or the most
    loaded one at the requested support when no support is needed; a joint range when the
    motion is kinematically out of reach); limiting_share: that actuator's static force at
    the requested support over its Table I force; detail: the sentence for people;
    duration_s / min_duration_s: a sit's or stand's requested and least duration [s] (the
    least None when no duration up to MAX_DURATION_S suffices; both None for the walk);
    field: the parameter to change when not feasible.
    """

    kind: str
    support: float
    feasible: bool
    min_body_weight_support: float | None
    limiting: str
    limiting_share: float | None
    detail: str
    duration_s: float | None = None
    min_duration_s: float | None = None
    field: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``exo feasibility --json`` contract (the durations for sit and stand only)."""
        answer: dict[str, Any] = {
            "motion": self.kind,
            "body_weight_support": self.support,
            "feasible": self.feasible,
            "min_body_weight_support": self.min_body_weight_support,
            "limiting": self.limiting,
            "limiting_share": self.limiting_share,
            "static_force_share": STATIC_FORCE_SHARE,
            "detail": self.detail,
        }
        if self.duration_s is not None:
            answer["duration_s"] = self.duration_s
            answer["min_duration_s"] = self.min_duration_s
            answer["dynamic_force_share"] = DYNAMIC_FORCE_SHARE
        return answer

    def refusal(self) -> Infeasible:
        """The error refusing this motion: Infeasible when it is out of kinematic reach
        (no limiting share), InsufficientDuration when it is too fast, InsufficientSupport
        otherwise."""
        if self.limiting_share is None:
            return Infeasible(self.limiting, self.detail)
        if self.field == InsufficientDuration.FIELD:
            return InsufficientDuration(self.limiting, self.detail, self.min_duration_s)
        return InsufficientSupport(self.limiting, self.detail, self.min_body_weight_support)


@dataclass(frozen=True)
class _Load:
    posture: str
    unsupported: NDArray[np.float64]
    slope: NDArray[np.float64]


def _postures(problem: Problem) -> list[tuple[str, NDArray, dict, tuple[str, ...]]]:
    """(label, q, sole placements, contacts) of the start and of every phase end."""
    start = problem.phases[0].soles
    result = [("start", problem.x0[: problem.exo.model.nq], start, BOTH_FEET)]
    for phase in problem.phases:
        result.append((phase.spec.label, phase.posture_target, phase.soles, phase.spec.contacts))
    return result


def _loads(problem: Problem) -> list[_Load]:
    return [
        _Load(label, *affine_actuator_forces(problem.exo, q, soles, contacts))
        for label, q, soles, contacts in _postures(problem)
    ]


def _support_interval(a: float, b: float, cap: float) -> tuple[float, float]:
    """Supports s with |a + b s| <= cap, as an interval (empty: lower > upper)."""
    if abs(b) < 1e-9:
        return (-math.inf, math.inf) if abs(a) <= cap else (math.inf, -math.inf)
    ends = sorted(((-cap - a) / b, (cap - a) / b))
    return ends[0], ends[1]


def _wearer_phrase(exo: ExoModel) -> str:
    wearer = exo.wearer
    if wearer is None:
        return "the robot alone"
    return f"a {wearer.height_m:g} m, {wearer.body_mass_kg:g} kg wearer"


def _static_answer(problem: Problem) -> Feasibility:
    """The answer from the rest postures alone (support only)."""
    specs = actuators()
    support = float(problem.params.body_weight_support)
    lower, upper = 0.0, MAX_BODY_WEIGHT_SUPPORT
    setter: Binding | None = None
    most: Binding | None = None
    for load in _loads(problem):
        at_support = load.unsupported + support * load.slope
        for i, spec in enumerate(specs):
            binding = Binding(spec, load.posture, float(at_support[i]))
            if most is None or binding.share > most.share:
                most = binding
            cap = STATIC_FORCE_SHARE * spec.limit
            low, high = _support_interval(float(load.unsupported[i]), float(load.slope[i]), cap)
            if low > lower:
                lower = low
                setter = Binding(spec, load.posture, float(load.unsupported[i]))
            upper = min(upper, high)
    assert most is not None
    who = f"{problem.kind} for {_wearer_phrase(problem.exo)}"
    if lower > upper:
        binding = setter or most
        return Feasibility(
            problem.kind,
            support,
            False,
            None,
            binding.limit,
            most.share,
            f"{who}: no body-weight support up to {MAX_BODY_WEIGHT_SUPPORT:g} keeps "
            f"{binding.actuator.name} within {STATIC_FORCE_SHARE:.0%} of its Table I force "
            f"(at {binding.posture}: {abs(binding.force):.0f} without support)",
        )
    least = math.ceil(max(lower, 0.0) / SUPPORT_STEP - 1e-9) * SUPPORT_STEP
    least = round(min(least, upper), 2)
    feasible = lower - 1e-9 <= support <= upper + 1e-9
    binding = setter if setter is not None and (not feasible or least > 0.0) else most
    unit = "N" if binding.actuator.kind == "linear" else "Nm"
    if feasible:
        detail = (
            f"{who} with body_weight_support {support:g}: every actuator within "
            f"{STATIC_FORCE_SHARE:.0%} of Table I at rest; the most loaded is "
            f"{most.actuator.name} at {most.posture} ({most.share:.0%})"
        )
    else:
        detail = (
            f"{who} needs {abs(float(binding.force)):.0f} {unit} of {binding.actuator.name} "
            f"at {binding.posture} without support, more than "
            f"{STATIC_FORCE_SHARE * binding.actuator.limit:.0f} {unit} "
            f"({STATIC_FORCE_SHARE:.0%} of Table I); body_weight_support {support:g} is "
            f"too little, at least {least:.2f} is needed"
        )
    return Feasibility(
        problem.kind,
        support,
        feasible,
        least,
        binding.limit,
        most.share,
        detail,
        field=None if feasible else InsufficientSupport.FIELD,
    )


def _least_duration(load: ReferenceLoad, support: float) -> tuple[float | None, int, int]:
    """(T_min [s] or None, sample, actuator) along the reference at support ``support``:
    the shortest duration keeping every |a + b s + c x| within DYNAMIC_FORCE_SHARE of Table
    I, x = (T_ref / T)^2; the sample and actuator that set it."""
    caps = DYNAMIC_FORCE_SHARE * np.array([spec.limit for spec in actuators()])
    static = load.unsupported + support * load.slope
    dynamic = load.dynamic
    if np.any(np.abs(static) > caps):
        sample, actuator = np.unravel_index(np.argmax(np.abs(static) / caps), static.shape)
        return None, int(sample), int(actuator)
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = np.where(
            np.abs(dynamic) > 1e-12, (np.sign(dynamic) * caps - static) / dynamic, np.inf
        )
    sample, actuator = np.unravel_index(np.argmin(reach), reach.shape)
    x_max = float(reach[sample, actuator])
    least = load.duration_s / math.sqrt(x_max) if x_max > 0.0 else None
    return least, int(sample), int(actuator)


def _rounded_duration(least_s: float, time_step_s: float) -> float | None:
    """The least duration on the DURATION_STEP_S grid, and at least MIN_DURATION_S, whose
    knots span at least least_s (None: longer than MAX_DURATION_S or than MAX_KNOTS time
    steps, which the parameters refuse)."""
    steps = math.ceil(max(least_s, MIN_DURATION_S) / DURATION_STEP_S - 1e-9)
    longest = min(MAX_DURATION_S, MAX_KNOTS * time_step_s)  # the parameters' own bounds
    while steps * DURATION_STEP_S <= longest + 1e-9:
        duration = round(steps * DURATION_STEP_S, 6)
        if knots_of(duration, time_step_s) * time_step_s >= least_s - 1e-9:
            return duration
        steps += 1
    return None


def _blend_supports(load: ReferenceLoad) -> tuple[float, float, int, int]:
    """(lower, upper, sample, actuator): the supports s keeping every |a + c + b s| within
    DYNAMIC_FORCE_SHARE of Table I along the reference at its own duration (x = 1), and
    the row that sets the lower end (lower > upper: none)."""
    specs = actuators()
    lower, upper, setter = 0.0, MAX_BODY_WEIGHT_SUPPORT, (0, 0)
    at_duration = load.unsupported + load.dynamic
    for sample in range(at_duration.shape[0]):
        for index, spec in enumerate(specs):
            low, high = _support_interval(
                float(at_duration[sample, index]),
                float(load.slope[sample, index]),
                DYNAMIC_FORCE_SHARE * spec.limit,
            )
            if low > lower:
                lower, setter = low, (sample, index)
            upper = min(upper, high)
    return lower, upper, *setter


def _with_pace(problem: Problem, answer: Feasibility) -> Feasibility:
    """The static answer of a sit or stand completed with its least duration.

    The reference is built at the requested duration (T_ref = knots x time step, x = 1), so
    the answer at the request is the largest |a + b s + c| over its samples. The least
    duration is for the requested support when that suffices at rest, for the least support
    otherwise; it is the least on the DURATION_STEP_S grid, or the request itself when that
    passes and lies between two grid points. When no duration suffices at that support (the
    blend passes a posture that needs more than Table I at rest), the refusal names
    ``body_weight_support`` with the least support along the blend at the requested duration.
    Raises Infeasible when a posture of the blend is out of an actuator's stroke.
    """
    duration = float(problem.params.duration_s)  # type: ignore[union-attr]
    if answer.min_body_weight_support is None:  # no support holds the postures at rest
        return replace(answer, duration_s=duration)
    support = answer.support if answer.feasible else answer.min_body_weight_support
    load = reference_actuator_forces(problem)
    least, _, _ = _least_duration(load, support)
    least_s = None if least is None else _rounded_duration(least, problem.time_step_s)
    forces = load.unsupported + support * load.slope + load.dynamic
    limits = np.array([spec.limit for spec in actuators()])
    sample, index = np.unravel_index(np.argmax(np.abs(forces) / limits), forces.shape)
    spec, force = actuators()[index], float(forces[sample, index])
    share, when_s = abs(force) / spec.limit, float(load.times_s[sample])
    if share <= DYNAMIC_FORCE_SHARE + 1e-9:
        least_s = duration if least_s is None or least_s > duration else least_s
        pace = replace(answer, duration_s=duration, min_duration_s=least_s)
        if not answer.feasible:
            return pace
        return replace(
            pace,
            detail=f"{answer.detail}; along its {load.duration_s:g} s reference at most "
            f"{share:.0%} ({spec.name} at t = {when_s:.2f} s)",
        )
    pace = replace(answer, duration_s=duration, min_duration_s=least_s)
    if not answer.feasible:
        return pace
    unit = "N" if spec.kind == "linear" else "Nm"
    asks = (
        f"{problem.kind} for {_wearer_phrase(problem.exo)} in {load.duration_s:g} s: its "
        f"reference asks {abs(force):.1f} {unit} of {spec.name} at t = {when_s:.2f} s, "
        f"{share:.0%} of its Table I {spec.limit:g} {unit} (allowed {DYNAMIC_FORCE_SHARE:.0%})"
    )
    common = {"limiting": Binding(spec, "reference", force).limit, "limiting_share": share}
    if least_s is not None:
        return replace(
            pace,
            feasible=False,
            field=InsufficientDuration.FIELD,
            detail=f"{asks}; duration_s {duration:g} is too short, at least {least_s:g} s is "
            "needed",
            **common,
        )
    lower, upper, *_ = _blend_supports(load)
    more = math.ceil(lower / SUPPORT_STEP - 1e-9) * SUPPORT_STEP
    if lower <= upper and support < more <= upper + 1e-9:
        return replace(
            pace,
            feasible=False,
            field=InsufficientSupport.FIELD,
            min_body_weight_support=round(more, 2),
            detail=f"{asks}; no duration up to {MAX_DURATION_S:g} s relieves it, "
            f"body_weight_support {support:g} is too little, at least {more:.2f} is needed",
            **common,
        )
    return replace(
        pace,
        feasible=False,
        field=InsufficientDuration.FIELD,
        min_body_weight_support=None,
        detail=f"{asks}; no duration up to {MAX_DURATION_S:g} s and no body_weight_support up "
        f"to {MAX_BODY_WEIGHT_SUPPORT:g} relieves it",
        **common,
    )


def analyse_problem(problem: Problem) -> Feasibility:
    """Feasibility of a built problem with its own ``body_weight_support`` (and, for a sit or
    stand, its own ``duration_s``). Thread-safe (the shared hybrid model is not)."""
    with SHARED_MODEL_LOCK:
        answer = _static_answer(problem)
        if len(problem.phases) != 1:
            return answer
        try:
            return _with_pace(problem, answer)
        except Infeasible as error:  # a posture of the blend is out of reach
            duration = float(problem.params.duration_s)  # type: ignore[union-attr]
            return _out_of_reach(problem.params, error, duration)


def _out_of_reach(params: Params, error: Infeasible, duration_s: float | None) -> Feasibility:
    """The answer for a motion out of kinematic reach: infeasible whatever the support."""
    return Feasibility(
        params.kind,
        float(params.body_weight_support),
        False,
        None,
        error.limit,
        None,
        error.detail,
        duration_s=duration_s,
    )


def analyse_motion(exo: ExoModel, params: Params) -> Feasibility:
    """Feasibility of motion ``params`` for ``exo`` (with its wearer), before any solve.

    A motion whose reference postures are out of reach (Table II ranges, actuator strokes;
    :mod:`solver.ocp.targets`) is infeasible whatever the support: min support None, the
    limit the one the reach check names.
    """
    with SHARED_MODEL_LOCK:
        try:
            problem = build_problem(exo, params)
        except Infeasible as error:
            return _out_of_reach(params, error, getattr(params, "duration_s", None))
        return analyse_problem(problem)


def require_feasible(problem: Problem) -> Feasibility:
    """The analysis of ``problem``; raises its refusal when not feasible: InsufficientSupport
    (field ``body_weight_support``) or InsufficientDuration (field ``duration_s``), the limit
    the binding actuator."""
    answer = analyse_problem(problem)
    if not answer.feasible:
        raise answer.refusal()
    return answer
