"""Feasibility of a motion for a wearer before any solve, and the least body-weight support.

The postures a motion must hold (its start and every phase-end reference posture of
:mod:`solver.ocp.problem`; a swing phase's with the stance sole alone) are loaded statically
(:mod:`solver.feasibility.static_load`). Each actuator force is affine in the support
fraction s, u_i(s) = a_i + b_i s, so the supports that keep every actuator within
STATIC_FORCE_SHARE of its Table I force form one interval [s_min, s_max]: the motion is
feasible with s when s lies in it, the least support is s_min rounded up to SUPPORT_STEP,
and the actuator that sets s_min is the one that binds first. docs/wearer.md has the
physics and the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.errors import Infeasible, InsufficientSupport
from solver.feasibility.static_load import affine_actuator_forces
from solver.model import ExoModel, actuators
from solver.model.limits import ActuatorSpec
from solver.ocp.params import MAX_BODY_WEIGHT_SUPPORT, Params
from solver.ocp.problem import Problem, build_problem
from solver.ocp.schedule import BOTH_FEET

# The plan may use this share of a Table I force at rest: the rest is the motion's own
# (accelerations within the comfort bounds, a CoP kept 3 cm inside the sole, the load
# transfer's ramps), which the solved motions need on top of the static load (docs/wearer.md).
STATIC_FORCE_SHARE = 0.85
SUPPORT_STEP = 0.01  # the least support is reported rounded up to this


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

    support: the requested fraction; feasible: whether it suffices; min_body_weight_support:
    the least fraction that does (None if none up to MAX_BODY_WEIGHT_SUPPORT does);
    limiting: the limit that binds (the actuator setting the least support, or the most
    loaded one at the requested support when no support is needed; a joint range when the
    motion is kinematically out of reach); limiting_share: that actuator's static force at
    the requested support over its Table I force; detail: the sentence for people.
    """

    kind: str
    support: float
    feasible: bool
    min_body_weight_support: float | None
    limiting: str
    limiting_share: float | None
    detail: str

    def to_dict(self) -> dict[str, Any]:
        """The ``exo feasibility --json`` contract."""
        return {
            "motion": self.kind,
            "body_weight_support": self.support,
            "feasible": self.feasible,
            "min_body_weight_support": self.min_body_weight_support,
            "limiting": self.limiting,
            "limiting_share": self.limiting_share,
            "static_force_share": STATIC_FORCE_SHARE,
            "detail": self.detail,
        }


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


def analyse_problem(problem: Problem) -> Feasibility:
    """Feasibility of a built problem with its own ``body_weight_support``."""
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
    return Feasibility(problem.kind, support, feasible, least, binding.limit, most.share, detail)


def analyse_motion(exo: ExoModel, params: Params) -> Feasibility:
    """Feasibility of motion ``params`` for ``exo`` (with its wearer), before any solve.

    A motion whose reference postures are out of reach (Table II ranges, actuator strokes;
    :mod:`solver.ocp.targets`) is infeasible whatever the support: min support None, the
    limit the one the reach check names.
    """
    try:
        problem = build_problem(exo, params)
    except Infeasible as error:
        return Feasibility(
            params.kind,
            float(params.body_weight_support),
            False,
            None,
            error.limit,
            None,
            error.detail,
        )
    return analyse_problem(problem)


def require_feasible(problem: Problem) -> Feasibility:
    """The analysis of ``problem``; raises InsufficientSupport (field ``body_weight_support``,
    limit the binding actuator) when its support does not make it feasible."""
    answer = analyse_problem(problem)
    if not answer.feasible:
        raise InsufficientSupport(answer.limiting, answer.detail, answer.min_body_weight_support)
    return answer
