"""What a report says about a session besides its signals: who, what, approval, outcome,
events, progress along the motion and the range of motion reached."""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from hardware.supervisor.faults import FaultClass
from server.errors import Conflict
from server.models import (
    Approval,
    AuditEntry,
    Patient,
    SessionState,
    TherapySession,
    Trajectory,
    User,
)
from solver.errors import InvalidTrajectoryFile
from solver.trajectory import Trajectory as Motion
from solver.trajectory import from_bytes

PRISMATIC_JOINTS = ("spine_x", "spine_y", "spine_z")  # and the knees: strokes in [m]
FAULT_CLASSES = frozenset(fault.value for fault in FaultClass)
MOVING_JOINT = 1e-4  # a joint whose planned range is below this [m or rad] did not move


class SessionNotRun(Conflict):
    """A report or export of a session that has not run (or is still running)."""

    code = "session_not_run"

    def __init__(self, session_id: int, state: SessionState) -> None:
        reason = (
            "is still running: its report is made once it has ended"
            if state is SessionState.RUNNING
            else "has never run: there is nothing recorded to report"
        )
        super().__init__(f"session {session_id} {reason}", field="session_id")
        self.session_id = session_id
        self.state = state


class UnreadableTrajectory(Conflict):
    """The session's stored trajectory file cannot be read (damaged or not a trajectory)."""

    code = "unreadable_trajectory"

    def __init__(self, session_id: int, error: InvalidTrajectoryFile) -> None:
        super().__init__(
            f"the stored trajectory of session {session_id} cannot be read: {error}",
            field="session_id",
        )
        self.session_id = session_id


@dataclass(frozen=True)
class Event:
    """One audited transition of the session: when, what, who, the details in words."""

    at: datetime
    action: str
    actor: str
    text: str
    details: dict[str, Any]


@dataclass(frozen=True)
class Outcome:
    """How the session ended: completed, or aborted by whom / which fault, which category."""

    state: str
    reason: str
    stopped_by: str | None
    fault_class: str | None
    category: int | None


@dataclass(frozen=True)
class JointRange:
    """Range of one independent joint over the part of the motion executed [m or rad]."""

    joint: str
    unit: str
    low: float
    high: float
    planned: float

    @property
    def reached(self) -> float:
        """Range reached [m or rad]."""
        return self.high - self.low


@dataclass(frozen=True)
class SessionFacts:
    """Everything of a session and its trajectory a report prints, except the signals."""

    session_id: int
    patient_id: int
    patient_code: str
    kind: str
    params: dict[str, Any]
    duration_planned_s: float
    therapist: str
    scheduled_by: str
    started_at: datetime | None
    ended_at: datetime | None
    approval_by: str
    approval_at: datetime
    content_hash: str
    validation_passed: bool
    checks_passed: int
    checks_failed: tuple[str, ...]
    outcome: Outcome
    events: tuple[Event, ...]
    motion: Motion

    @property
    def date(self) -> datetime:
        """The session's date: when it started (else when it was scheduled)."""
        return self.started_at or self.ended_at or self.approval_at

    def steps(self, reached_s: float) -> tuple[int, int]:
        """(completed, planned) steps of a walk; phases for sit and stand."""
        labels = self.motion.phases
        time_s = self.motion.time_s
        counted = [p for p in dict.fromkeys(labels) if p.startswith("swing")] or list(
            dict.fromkeys(labels)
        )
        done = 0
        for label in counted:
            end = time_s[len(labels) - labels[::-1].index(label)]
            done += bool(end <= reached_s + 1e-3)
        return done, len(counted)

    def joint_ranges(self, reached_s: float) -> tuple[JointRange, ...]:
        """Planned joint positions over ``[0, reached_s]`` (the path the robot followed)."""
        motion = self.motion
        executed = motion.time_s <= motion.time_s[0] + reached_s + 1e-9
        ranges = []
        for name in motion.joint_names:
            values = motion.joint_positions(name)
            planned = float(np.ptp(values))
            if planned < MOVING_JOINT:
                continue
            done = values[executed] if executed.any() else values[:1]
            unit = "m" if name.endswith("knee") or name in PRISMATIC_JOINTS else "rad"
            ranges.append(JointRange(name, unit, float(done.min()), float(done.max()), planned))
        return tuple(ranges)


def _username(session: Session, user_id: int | None) -> str:
    user = session.get(User, user_id) if user_id is not None else None
    return user.username if user is not None else "-"


def _checks(validation: Any, prefix: str = "") -> list[tuple[str, bool]]:
    found = []
    if isinstance(validation, dict):
        if "passed" in validation and "value" in validation:
            return [(prefix, bool(validation["passed"]))]
        for key, value in validation.items():
            found += _checks(value, f"{prefix}.{key}" if prefix else str(key))
    return found


_EVENT_DETAILS = ("code", "actuator", "reason", "message", "category", "preflight_passed")


def _event(entry: AuditEntry) -> Event:
    """The entry as an event of the report, at the time it happened: the supervisor's
    ``occurred_at`` (its record may have been written long after, the database out of
    reach), else the entry's own time."""
    details = entry.details or {}
    words = [f"{key} {details[key]}" for key in _EVENT_DETAILS if details.get(key) is not None]
    action = entry.action.removeprefix("supervisor.")
    at = entry.at
    if isinstance(details.get("occurred_at"), str):
        at = datetime.fromisoformat(details["occurred_at"])
    return Event(at, action, entry.actor, "; ".join(words), dict(details))


def parse_outcome(
    state: SessionState, end_reason: str | None, first_fault: str | None = None
) -> Outcome:
    """Who or what stopped the session and the stop category, from its ``end_reason``
    (``"operator_stop by ther_a (stop category 2)"``, ``"completed"``, ...); the fault class
    is the reason's first word when it names one, else ``first_fault`` (the code of the
    session's first audited fault)."""
    reason = end_reason or state.value
    if state is not SessionState.ABORTED:
        return Outcome(state.value, reason, None, None, None)
    by = re.search(r" by (\S+)", reason)
    category = re.search(r"stop category (\d)", reason)
    first = reason.split(" ", 1)[0]
    return Outcome(
        state.value,
        reason,
        by.group(1) if by else None,
        first if first in FAULT_CLASSES else first_fault,
        int(category.group(1)) if category else None,
    )


def require_ran(therapy: TherapySession) -> None:
    """SessionNotRun unless the session has ended (completed or aborted)."""
    if therapy.state not in (SessionState.COMPLETED, SessionState.ABORTED):
        raise SessionNotRun(therapy.id, therapy.state)


def session_facts(session: Session, therapy: TherapySession) -> SessionFacts:
    """The facts of an ended session (SessionNotRun otherwise)."""
    require_ran(therapy)
    patient = session.get(Patient, therapy.patient_id)
    trajectory = session.get(Trajectory, therapy.trajectory_id)
    approval = session.get(Approval, therapy.approval_id)
    entries = session.scalars(
        select(AuditEntry)
        .where(
            AuditEntry.target == f"session:{therapy.id}",
            AuditEntry.action.startswith("supervisor."),  # not who read its reports
        )
        .order_by(AuditEntry.id)
    ).all()
    starter = next((e.actor for e in entries if e.action == "supervisor.start"), None)
    checks = _checks(trajectory.validation)
    events = tuple(_event(e) for e in entries)
    try:
        motion = from_bytes(trajectory.file)
    except InvalidTrajectoryFile as error:
        raise UnreadableTrajectory(therapy.id, error) from error
    return SessionFacts(
        session_id=therapy.id,
        patient_id=patient.id,
        patient_code=patient.code,
        kind=motion.kind,
        params=dict(motion.params),
        duration_planned_s=float(motion.time_s[-1] - motion.time_s[0]),
        therapist=starter or _username(session, therapy.created_by_id),
        scheduled_by=_username(session, therapy.created_by_id),
        started_at=therapy.started_at,
        ended_at=therapy.ended_at,
        approval_by=_username(session, approval.approved_by_id),
        approval_at=approval.approved_at,
        content_hash=approval.content_hash,
        validation_passed=trajectory.validation_passed,
        checks_passed=sum(ok for _, ok in checks),
        checks_failed=tuple(name for name, ok in checks if not ok),
        outcome=parse_outcome(
            therapy.state,
            therapy.end_reason,
            next((e.details.get("code") for e in events if e.action == "fault"), None),
        ),
        events=events,
        motion=motion,
    )
