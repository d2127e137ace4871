"""Queue transitions, each one short write transaction.

A claim takes the oldest job that is queued, or running with an expired lease (its worker
died). On PostgreSQL the candidate row is locked with ``FOR UPDATE SKIP LOCKED``, so
workers on many machines never wait on each other; on SQLite ``BEGIN IMMEDIATE`` makes
the whole claim one serialised write. Every later write by the worker names its
``lease_token`` and changes nothing once the token is no longer the job's.

Lease times come from the database's clock (:func:`lease_clock`), not the worker's: workers
on several machines agree on when a lease expired even if their clocks drift.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import func, or_, select, update
from sqlalchemy.orm import Session

from server.db.types import utc_now
from server.errors import Conflict, LeaseLost
from server.models import Job, JobState, MotionRequest, Patient, Trajectory


def lease_clock(session: Session) -> datetime:
    """Now, by the database's clock on PostgreSQL (shared by all machines), else this one's.

    SQLite is a local file: every worker of it runs on this machine, under one clock.
    """
    if session.get_bind().dialect.name == "postgresql":
        return session.scalar(select(func.statement_timestamp())).astimezone(UTC)
    return utc_now()


@dataclass(frozen=True)
class Claim:
    """What a worker needs to run a claimed job."""

    job_id: int
    lease_token: str
    attempt: int
    patient_id: int
    kind: str
    params: dict[str, Any]
    wearer: dict[str, float]


def claim_next(
    session: Session, worker_id: str, *, lease_s: float, max_attempts: int
) -> Claim | None:
    """Claim the next runnable job for ``worker_id`` with a lease of ``lease_s`` [s].

    Jobs whose lease expired after ``max_attempts`` claims are failed (or cancelled, if
    cancellation was asked) on the way, with their reason.
    """
    while True:
        now = lease_clock(session)
        job = session.scalars(
            select(Job)
            .where(
                or_(
                    Job.state == JobState.QUEUED,
                    (Job.state == JobState.RUNNING) & (Job.lease_expires_at < now),
                )
            )
            .order_by(Job.id)
            .limit(1)
            .with_for_update(skip_locked=True)
        ).first()
        if job is None:
            return None
        if job.state == JobState.RUNNING and _retire_abandoned(job, max_attempts):
            continue
        job.state = JobState.RUNNING
        job.attempts += 1
        job.lease_owner = worker_id
        job.lease_token = secrets.token_hex(16)
        job.lease_expires_at = now + timedelta(seconds=lease_s)
        job.started_at = job.started_at or now
        request = session.get(MotionRequest, job.motion_request_id)
        patient = session.get(Patient, request.patient_id)
        session.flush()
        return Claim(
            job_id=job.id,
            lease_token=job.lease_token,
            attempt=job.attempts,
            patient_id=request.patient_id,
            kind=request.type.value,
            params=dict(request.params),
            wearer=patient.wearer,
        )


def _retire_abandoned(job: Job, max_attempts: int) -> bool:
    """End a job whose worker died, if it was cancelled or used up its attempts."""
    lost_owner = job.lease_owner
    if job.cancel_requested:
        _finish(job, JobState.CANCELLED, None)
        return True
    if job.attempts >= max_attempts:
        _finish(
            job,
            JobState.FAILED,
            {
                "type": "lease_expired",
                "message": f"worker {lost_owner} stopped heartbeating; "
                f"gave up after {job.attempts} attempts",
            },
        )
        return True
    return False


def _finish(job: Job, state: JobState, error: dict[str, Any] | None) -> None:
    job.state = state
    job.error = error
    job.lease_owner = None
    job.lease_token = None
    job.lease_expires_at = None
    job.finished_at = utc_now()


def _owned(session: Session, job_id: int, lease_token: str, worker_id: str) -> Job:
    job = session.scalars(select(Job).where(Job.id == job_id).with_for_update()).first()
    if job is None or job.lease_token != lease_token or job.state != JobState.RUNNING:
        raise LeaseLost(job_id, worker_id)
    return job


def heartbeat(
    session: Session,
    job_id: int,
    lease_token: str,
    worker_id: str,
    *,
    lease_s: float,
    progress: dict[str, Any] | None,
) -> bool:
    """Renew the lease by ``lease_s`` [s], store ``progress`` if given; return cancel_requested.

    Raises :class:`LeaseLost` when the job is no longer this claim's.
    """
    values: dict[str, Any] = {"lease_expires_at": lease_clock(session) + timedelta(seconds=lease_s)}
    if progress is not None:
        values["progress"] = progress
        values["progress_seq"] = Job.progress_seq + 1
    renewed = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.lease_token == lease_token, Job.state == JobState.RUNNING)
        .values(**values)
        .returning(Job.cancel_requested)
    ).first()
    if renewed is None:
        raise LeaseLost(job_id, worker_id)
    return bool(renewed.cancel_requested)


def complete(session: Session, claim: Claim, worker_id: str, trajectory: Trajectory) -> Trajectory:
    """Store ``trajectory`` and mark the job succeeded, if the claim still holds."""
    job = _owned(session, claim.job_id, claim.lease_token, worker_id)
    session.add(trajectory)
    session.flush()
    job.progress = {**(job.progress or {}), "fraction": 1.0}
    job.progress_seq += 1
    _finish(job, JobState.SUCCEEDED, None)
    return trajectory


def fail(session: Session, claim: Claim, worker_id: str, error: dict[str, Any]) -> None:
    """Mark the job failed with ``error`` ({type, message, ...}), if the claim still holds."""
    _finish(_owned(session, claim.job_id, claim.lease_token, worker_id), JobState.FAILED, error)


def mark_cancelled(session: Session, claim: Claim, worker_id: str) -> None:
    """Mark the job cancelled after its runner stopped on request."""
    _finish(_owned(session, claim.job_id, claim.lease_token, worker_id), JobState.CANCELLED, None)


def release(session: Session, claim: Claim, worker_id: str) -> None:
    """Give the job back to the queue (worker shutting down); the attempt is not counted."""
    job = _owned(session, claim.job_id, claim.lease_token, worker_id)
    job.state = JobState.QUEUED
    job.attempts -= 1
    job.lease_owner = None
    job.lease_token = None
    job.lease_expires_at = None


def request_cancel(session: Session, job: Job) -> None:
    """Cancel a queued job at once; ask a running one's worker to stop.

    Both are conditional updates on the job's current state, not on ``job`` as read
    earlier: a worker that claimed or finished the job meanwhile wins, and ``job`` is
    refreshed to what the database holds. Raises :class:`Conflict` for a finished job.
    """
    cancelled = session.execute(
        update(Job)
        .where(Job.id == job.id, Job.state == JobState.QUEUED)
        .values(
            state=JobState.CANCELLED,
            lease_owner=None,
            lease_token=None,
            lease_expires_at=None,
            finished_at=utc_now(),
        )
    )
    if cancelled.rowcount == 0:
        session.execute(
            update(Job)
            .where(Job.id == job.id, Job.state == JobState.RUNNING)
            .values(cancel_requested=True)
        )
    session.refresh(job)
    if cancelled.rowcount == 0 and job.state.terminal:
        raise Conflict(f"job {job.id} is already {job.state.value}")
