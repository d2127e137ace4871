"""What the supervisor reads from and writes to the database, the record of every session.

Reading: :func:`load_runnable` applies the arming rules (a scheduled session, its trajectory
approved now by the rule of :mod:`server.approvals`, for the session's patient, planned for
that patient's model). Writing: session state changes and every lifecycle transition are
audited in one durable transaction; reference vs measured samples go in batches
(:mod:`server.session_logs`); a session left ``running`` by a killed supervisor is marked
aborted with the reason when the next one starts.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import OperationalError

from server import approvals
from server.audit import chain
from server.db.engine import gave_up_on_a_lock, is_deadlock, lost_at_commit, lost_the_database
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import Conflict
from server.models import Approval, Patient, SessionState, TherapySession, Trajectory, User
from server.session_logs import append_batch
from server.supervisor.channel import CommandRefused
from solver.errors import InvalidTrajectoryFile
from solver.jobs import parse_wearer
from solver.model import ExoModel, build_model
from solver.trajectory import Trajectory as Motion
from solver.trajectory import from_bytes

log = logging.getLogger(__name__)
# Attempts of one record while the database is busy (another process holds its write lock
# past the lock timeout: three, 30 s on SQLite's default busy_timeout) or out of reach,
# before it is lost, where no ``until`` event bounds them instead (persist)
RECORD_ATTEMPTS = 3
# The pause before the second attempt when the database was out of reach [s]; each next one
# waits that much longer, up to RECORD_RETRY_PAUSE_MAX_S
RECORD_RETRY_PAUSE_S = 1.0
RECORD_RETRY_PAUSE_MAX_S = 5.0
# Without a bound on the attempts (the recorder's): the shortest pause between two [s], a
# refusal logged at the first attempt and then at most once every RECORD_LOG_EVERY_S [s],
# as an error once the record has waited RECORD_ESCALATE_S [s]
RECORD_RETRY_PAUSE_MIN_S = 0.2
RECORD_LOG_EVERY_S = 30.0
RECORD_ESCALATE_S = 60.0


@dataclass(frozen=True)
class RunnableSession:
    """A session that may be armed: its motion, model and the hash it was approved at."""

    session_id: int
    patient_id: int
    trajectory_id: int
    content_hash: str
    kind: str
    motion: Motion
    exo: ExoModel
    wearer: dict[str, float] | None
    trajectory_file: bytes


_REFUSED_STATES = {
    SessionState.COMPLETED: ("session_completed", "a completed session is never run again"),
    SessionState.ABORTED: (
        "session_aborted",
        "an aborted session cannot resume: schedule a new one",
    ),
    SessionState.RUNNING: ("session_running", "the session is already running"),
}


def load_runnable(db: Database, session_id: int) -> RunnableSession:
    """The session ``session_id`` if it may be armed now; CommandRefused says why not."""
    with db.session("read") as session:
        therapy = session.get(TherapySession, session_id)
        if therapy is None:
            raise CommandRefused("not_found", f"session {session_id} does not exist")
        if therapy.state in _REFUSED_STATES:
            raise CommandRefused(*_REFUSED_STATES[therapy.state])
        trajectory = session.get(Trajectory, therapy.trajectory_id)
        if trajectory is None or trajectory.patient_id != therapy.patient_id:
            raise CommandRefused("wrong_patient", "the trajectory is not of the session's patient")
        try:
            current = approvals.require_approval(session, trajectory, field="trajectory_id")
        except Conflict as error:
            raise CommandRefused("not_approved", str(error)) from error
        pinned = session.get(Approval, therapy.approval_id)
        if pinned is None or pinned.content_hash != current.content_hash:
            raise CommandRefused(
                "not_approved", "the session's approval is not the trajectory's current one"
            )
        patient = session.get(Patient, therapy.patient_id)
        exo = build_model(parse_wearer(patient.wearer))
        try:
            motion = from_bytes(trajectory.file)
        except InvalidTrajectoryFile as error:
            raise CommandRefused(
                "unreadable_trajectory", f"the stored trajectory cannot be read: {error}"
            ) from error
        if motion.model_identity != exo.identity:
            raise CommandRefused(
                "wrong_model", "the trajectory was planned for another model of this patient"
            )
        return RunnableSession(
            session_id,
            therapy.patient_id,
            trajectory.id,
            current.content_hash,
            motion.kind,
            motion,
            exo,
            patient.wearer,
            trajectory.file,
        )


def record_transition(
    db: Database,
    session_id: int | None,
    action: str,
    actor_id: int | None,
    details: dict[str, Any],
    *,
    state: SessionState | None = None,
    end_reason: str | None = None,
    occurred_at: datetime | None = None,
) -> None:
    """Audit ``action`` (``supervisor.arm``, ``supervisor.fault`` ...) and move the session;
    its start or end time is ``occurred_at`` (when the supervisor saw it; now if None)."""
    with db.transaction("durable") as session:
        actor = session.get(User, actor_id) if actor_id is not None else None
        if session_id is not None and state is not None:
            therapy = session.get(TherapySession, session_id)
            if therapy is not None:
                therapy.state = state
                if state is SessionState.RUNNING:
                    therapy.started_at = occurred_at or utc_now()
                if state in (SessionState.COMPLETED, SessionState.ABORTED):
                    therapy.ended_at = occurred_at or utc_now()
                    therapy.end_reason = end_reason
        target = f"session:{session_id}" if session_id is not None else "supervisor"
        chain.append(session, action, actor=actor, target=target, details=details)


def write_batch(
    db: Database,
    session_id: int,
    t_start_s: float,
    period_s: float,
    channels: Sequence[str],
    reference: Sequence[Sequence[float]],
    measured: Sequence[Sequence[float]],
) -> None:
    """One batch of samples, committed on return."""
    with db.transaction("write") as session:
        append_batch(
            session,
            session_id,
            t_start_s=t_start_s,
            period_s=period_s,
            channels=channels,
            reference=reference,
            measured=measured,
        )


def persist(
    what: str,
    write: Callable[[], None],
    attempts: int = RECORD_ATTEMPTS,
    pause_s: float = RECORD_RETRY_PAUSE_S,
    until: threading.Event | None = None,
) -> bool:
    """Run ``write`` (one record's transaction) and run it again while the database gives
    up on a lock that another transaction holds (each attempt waits the database's own lock
    timeout: SQLite's ``busy_timeout``) or is out of reach (a connection lost, a server
    restarting: after ``pause_s`` [s] times the attempts so far, at most
    RECORD_RETRY_PAUSE_MAX_S), ``attempts`` times in all, or, given ``until``, for as long
    as it takes until ``until`` is set (the recorder's: a record is never dropped because
    the database was away for a while; the records behind it wait in their queue, in order;
    at least RECORD_RETRY_PAUSE_MIN_S between attempts, the refusals logged at most every
    RECORD_LOG_EVERY_S).
    A failed attempt rolled back, so running it again writes the record once; a connection
    lost as the commit went out may have committed it, so that one is not run again (it
    would write the batch or the audit entry twice). Any other error, the last refused
    attempt and a record still refused when ``until`` is set are logged as the record
    ``what`` lost (or, at the commit, perhaps written): the recorder's boundary, where the
    next records go on. Whether the record was written for certain."""
    began = time.monotonic()
    attempt, logged_s = 0, 0.0
    while True:
        attempt += 1
        try:
            write()
        except OperationalError as error:
            busy = gave_up_on_a_lock(error)
            lost = lost_the_database(error) and not lost_at_commit(error)
            again = until is not None or attempt < attempts
            if again and (busy or lost):
                waited_s = time.monotonic() - began
                if until is None or attempt == 1 or waited_s - logged_s >= RECORD_LOG_EVERY_S:
                    logged_s = waited_s
                    _log_refusal(what, error, busy, attempt, waited_s, until is None, attempts)
                pause = min(pause_s * attempt, RECORD_RETRY_PAUSE_MAX_S) if lost else 0.0
                if until is None:
                    time.sleep(pause)
                    continue
                # at least the minimum: a refusal that comes back at once is not a spin
                if not until.wait(max(pause, RECORD_RETRY_PAUSE_MIN_S)):
                    continue
                why = "busy" if busy else "out of reach"  # until set: the recorder is stopping
                log.error(
                    "%s not written: the recorder was stopped while the database was %s", what, why
                )
                return False
            if lost_at_commit(error):
                log.error(
                    "%s may not have been written: its connection was lost at the commit: %s",
                    what,
                    error.orig,
                )
            else:
                log.exception("%s could not be written", what)
        except Exception:
            log.exception("%s could not be written", what)
        else:
            if attempt > 1:
                log.warning(
                    "%s written at attempt %d, %.1f s after the first",
                    what,
                    attempt,
                    time.monotonic() - began,
                )
            return True
        return False


def _log_refusal(
    what: str,
    error: OperationalError,
    busy: bool,
    attempt: int,
    waited_s: float,
    bounded: bool,
    attempts: int,
) -> None:
    """A refused attempt, as a warning; as an error for a deadlock (a lock-order bug) or a
    record held back RECORD_ESCALATE_S or longer (a database that does not come back)."""
    late = waited_s >= RECORD_ESCALATE_S
    of = f" of {attempts}" if bounded else f", {waited_s:.0f} s; trying until it is written"
    log.log(
        logging.ERROR if is_deadlock(error) or late else logging.WARNING,
        "%s: the database is %s (attempt %d%s): %s",
        what,
        "busy" if busy else "out of reach",
        attempt,
        of,
        error.orig,
    )


def abort_orphans(db: Database, reason: str) -> list[int]:
    """Mark every ``running`` session aborted with ``reason``; their ids (restart recovery)."""
    with db.transaction("durable") as session:
        running = session.scalars(
            select(TherapySession).where(TherapySession.state == SessionState.RUNNING)
        ).all()
        for therapy in running:
            therapy.state = SessionState.ABORTED
            therapy.ended_at = utc_now()
            therapy.end_reason = reason
            chain.append(
                session,
                "supervisor.abort_orphan",
                actor=None,
                target=f"session:{therapy.id}",
                details={"reason": reason},
            )
        return [therapy.id for therapy in running]
