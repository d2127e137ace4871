"""The worker: claims jobs, runs the solver with a heartbeat, stores results.

One thread runs the solver; a heartbeat thread renews the lease every
``Settings.heartbeat_s`` and writes the latest progress at most every
``Settings.progress_interval_s``, so a slow solver iteration never lets the lease lapse.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session

from server.db.sessions import Database
from server.errors import LeaseLost
from server.models import Trajectory
from server.queue import claims
from server.queue.claims import Claim
from server.queue.json_safe import json_safe
from server.queue.runner import (
    JobRunner,
    MalformedResult,
    describe_error,
    is_cancellation,
    read_result,
    resolve_hook,
    resolve_runner,
    run_warm_up,
)
from server.settings import Settings
from server.storage.series import pack_series

log = logging.getLogger(__name__)
PROGRESS_KEYS = ("iteration", "cost", "feasibility", "fraction")
# Longest wait [s] after database errors in a row (the wait doubles from worker_poll_s).
DB_ERROR_BACKOFF_MAX_S = 5.0


def default_worker_id() -> str:
    """``host:pid``, unique among live workers sharing one database."""
    return f"{socket.gethostname()}:{os.getpid()}"


class Heartbeat:
    """Lease renewal and progress publication for one claim, on a background thread."""

    def __init__(self, db: Database, settings: Settings, claim: Claim, worker_id: str) -> None:
        self._db = db
        self._settings = settings
        self._claim = claim
        self._worker_id = worker_id
        self._lock = threading.Lock()
        self._pending: dict[str, Any] | None = None
        self._stop = threading.Event()
        self.cancel_requested = False
        self.lease_lost = False
        self._thread = threading.Thread(target=self._run, name=f"heartbeat-{claim.job_id}")

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def on_progress(self, progress: dict[str, Any]) -> None:
        """The runner's callback: keep the newest progress for the next write."""
        report = {key: json_safe(progress.get(key)) for key in PROGRESS_KEYS}
        with self._lock:
            self._pending = report

    def _run(self) -> None:
        period_s = min(self._settings.heartbeat_s, self._settings.progress_interval_s)
        last_beat = last_renewal = time.monotonic()
        while not self._stop.wait(period_s) and not self.lease_lost:
            with self._lock:
                progress, self._pending = self._pending, None
            if progress is None and time.monotonic() - last_beat < self._settings.heartbeat_s:
                continue
            try:
                with self._db.transaction("write") as session:
                    self.cancel_requested = claims.heartbeat(
                        session,
                        self._claim.job_id,
                        self._claim.lease_token,
                        self._worker_id,
                        lease_s=self._settings.lease_s,
                        progress=progress,
                    )
            except LeaseLost:
                log.warning("lost the lease of job %d", self._claim.job_id)
                self.lease_lost = True
            except SQLAlchemyError as error:  # retried next period, within the lease
                self._on_failed_renewal(error, progress, last_renewal)
            else:
                last_beat = last_renewal = time.monotonic()

    def _on_failed_renewal(
        self, error: SQLAlchemyError, progress: dict[str, Any] | None, last_renewal: float
    ) -> None:
        """Keep the unsent progress; give the lease up once ``lease_s`` passed unrenewed.

        Past that point another worker may already hold the job, so the runner is stopped
        (``should_cancel`` turns True) instead of solving on for nothing.
        """
        log.warning("heartbeat of job %d failed: %s", self._claim.job_id, error)
        with self._lock:
            if self._pending is None:
                self._pending = progress
        if time.monotonic() - last_renewal >= self._settings.lease_s:
            log.warning(
                "job %d: no renewal for %.1f s (lease_s); giving the lease up",
                self._claim.job_id,
                self._settings.lease_s,
            )
            self.lease_lost = True


class Worker:
    """Runs queued jobs until :meth:`stop` is called (e.g. from a signal handler)."""

    def __init__(
        self,
        db: Database,
        settings: Settings,
        *,
        worker_id: str | None = None,
        runner: JobRunner | None = None,
    ) -> None:
        self.db = db
        self.settings = settings
        self.worker_id = worker_id or default_worker_id()
        self.runner = runner or resolve_runner(settings.job_runner)
        # the configured runner's module hooks, not a given runner's (tests pass their own)
        configured = runner is None
        self.warm_up = resolve_hook(settings.job_runner, "warm_up") if configured else None
        self.after_job = resolve_hook(settings.job_runner, "after_job") if configured else None
        self._stopping = threading.Event()

    def stop(self) -> None:
        """Ask the loop to end; a running job is handed back to the queue."""
        self._stopping.set()

    def run(self, *, max_jobs: int | None = None) -> int:
        """Process jobs until stopped (or ``max_jobs`` were run); return how many were run.

        First the runner's warm-up, if it has one: a job queued meanwhile waits for it, as it
        would have waited inside its own first run; one that fails is logged and the jobs
        build what they need themselves."""
        self._warm_up()
        done = 0
        backoff_s = self.settings.worker_poll_s
        while not self._stopping.is_set() and (max_jobs is None or done < max_jobs):
            try:
                ran = self.run_one()
            except SQLAlchemyError as error:  # e.g. database locked or unreachable: retry
                log.warning("database error, retrying in %.2f s: %s", backoff_s, error)
                self._stopping.wait(backoff_s)
                backoff_s = min(2 * backoff_s, DB_ERROR_BACKOFF_MAX_S)
                continue
            backoff_s = self.settings.worker_poll_s
            if ran:
                done += 1
            else:
                self._stopping.wait(self.settings.worker_poll_s)
        return done

    def _warm_up(self) -> None:
        if self.warm_up is None or self._stopping.is_set():
            return
        run_warm_up(self.warm_up, self.settings.job_runner, log)

    def run_one(self) -> bool:
        """Claim and run one job; False when the queue had none."""
        with self.db.transaction("write") as session:
            claim = claims.claim_next(
                session,
                self.worker_id,
                lease_s=self.settings.lease_s,
                max_attempts=self.settings.max_attempts,
            )
        if claim is None:
            return False
        log.info("job %d: attempt %d on %s", claim.job_id, claim.attempt, self.worker_id)
        try:
            self._execute(claim)
        except LeaseLost:
            log.warning("job %d: lease lost; result discarded", claim.job_id)
        finally:
            self._after_job(claim)
        return True

    def _after_job(self, claim: Claim) -> None:
        """The runner's ``after_job`` hook, once the job's outcome is stored (or it ended
        otherwise), in the thread that ran the job: what the job left to do that its result
        did not wait on (the casadi functions it built, written to their cache). A failure
        is logged, never raised: the job is over."""
        if self.after_job is None:
            return
        try:
            self.after_job()
        except Exception:
            log.exception("job %d: the runner's after-job hook failed", claim.job_id)

    def _execute(self, claim: Claim) -> None:
        with Heartbeat(self.db, self.settings, claim, self.worker_id) as beat:

            def should_cancel() -> bool:
                return beat.cancel_requested or beat.lease_lost or self._stopping.is_set()

            try:
                result = self.runner(
                    claim.kind,
                    claim.params,
                    wearer=claim.wearer,
                    on_progress=beat.on_progress,
                    should_cancel=should_cancel,
                )
            except Exception as error:  # the job boundary: any runner failure ends the job
                if beat.lease_lost:  # the job is no longer ours to end: it will be reclaimed
                    raise LeaseLost(claim.job_id, self.worker_id) from error
                self._record_stop(claim, error, user_cancelled=beat.cancel_requested)
                return
        if beat.lease_lost:
            raise LeaseLost(claim.job_id, self.worker_id)
        try:
            output = read_result(result)
        except MalformedResult as error:
            self._record_stop(claim, error, user_cancelled=False)
            return
        series = pack_series(output.series)

        def store(session: Session) -> None:
            trajectory = Trajectory(
                job_id=claim.job_id,
                patient_id=claim.patient_id,
                file=output.trajectory_file,
                content_hash=output.content_hash,
                summary=output.summary,
                validation=output.validation,
                validation_passed=output.validation_passed,
                series=series,
            )
            claims.complete(session, claim, self.worker_id, trajectory)

        self._write_outcome(claim, store)
        log.info("job %d: succeeded", claim.job_id)

    def _write_outcome(self, claim: Claim, write: Callable[[Session], None]) -> None:
        """Run ``write`` in a write transaction, retried on database errors for ``lease_s``.

        A solved job's result is not thrown away for a briefly locked database; the claim's
        token still guards the write (:class:`LeaseLost` once another worker took over).
        """
        deadline = time.monotonic() + self.settings.lease_s
        backoff_s = self.settings.worker_poll_s
        while True:
            try:
                with self.db.transaction("write") as session:
                    write(session)
                return
            except SQLAlchemyError as error:
                if time.monotonic() + backoff_s > deadline:
                    raise
                log.warning("job %d: storing the outcome failed, retrying: %s", claim.job_id, error)
                time.sleep(backoff_s)
                backoff_s = min(2 * backoff_s, DB_ERROR_BACKOFF_MAX_S)

    def _record_stop(self, claim: Claim, error: Exception, *, user_cancelled: bool) -> None:
        """Cancelled by a user, handed back on shutdown, or failed with the error's reason."""
        self._write_outcome(
            claim, lambda session: self._stop_in(session, claim, error, user_cancelled)
        )

    def _stop_in(
        self, session: Session, claim: Claim, error: Exception, user_cancelled: bool
    ) -> None:
        if user_cancelled:
            claims.mark_cancelled(session, claim, self.worker_id)
        elif self._stopping.is_set() and is_cancellation(error):
            claims.release(session, claim, self.worker_id)
        else:
            log.warning("job %d failed: %s", claim.job_id, error)
            claims.fail(session, claim, self.worker_id, describe_error(error))
