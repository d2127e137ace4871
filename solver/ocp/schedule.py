"""Contact schedules as data: which soles touch the floor in each phase, and for how long.

A motion is a tuple of :class:`PhaseSpec`; one stage factory turns every phase into action
models (``fddp``) or transcription stages (``casadi``), so no backend hard-codes a gait.
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.model import SOLE_FRAMES
from solver.ocp.params import SitParams, StandParams, WalkParams, knots_of

BOTH_FEET: tuple[str, str] = SOLE_FRAMES
SOLE_OF_FOOT: dict[str, str] = {"right": SOLE_FRAMES[0], "left": SOLE_FRAMES[1]}


@dataclass(frozen=True)
class PhaseSpec:
    """One phase of a motion.

    label: unique name (``"support_2"``, ``"swing_2"``); knots: number of shooting intervals;
    contacts: sole frames in contact; swing_frame: the sole moving forward (swing phases);
    stance_frame: the sole the CoM is moved over (walking phases), None for sit/stand.
    """

    label: str
    knots: int
    contacts: tuple[str, ...]
    swing_frame: str | None = None
    stance_frame: str | None = None


def sit_schedule(params: SitParams | StandParams) -> tuple[PhaseSpec, ...]:
    """One double-support phase (sitting and standing, paper Sec. III-C-1)."""
    return (PhaseSpec(params.kind, knots_of(params.duration_s, params.time_step_s), BOTH_FEET),)


def swinging_feet(params: WalkParams) -> tuple[str, ...]:
    """Sole frame swinging at each step, alternating from ``params.first_foot``."""
    order = ("left", "right") if params.first_foot == "left" else ("right", "left")
    return tuple(SOLE_OF_FOOT[order[step % 2]] for step in range(params.steps))


def walk_schedule(params: WalkParams) -> tuple[PhaseSpec, ...]:
    """Static walk: per step a support phase (both feet, CoM over the stance foot) then a
    swing phase (stance foot only), closed by a support phase re-centring the CoM."""
    support = knots_of(params.support_duration_s, params.time_step_s)
    swing = knots_of(params.swing_duration_s, params.time_step_s)
    phases: list[PhaseSpec] = []
    for step, swing_frame in enumerate(swinging_feet(params), start=1):
        stance = next(frame for frame in BOTH_FEET if frame != swing_frame)
        phases.append(PhaseSpec(f"support_{step}", support, BOTH_FEET, stance_frame=stance))
        phases.append(PhaseSpec(f"swing_{step}", swing, (stance,), swing_frame, stance))
    phases.append(PhaseSpec("support_final", support, BOTH_FEET))
    return tuple(phases)
