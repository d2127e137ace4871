"""The supervisor process: the hardware supervisor wired to the database and the channel.

On start it marks every session a killed supervisor left ``running`` as aborted, brings the
robot up (the simulated one on the virtual buses by default) and serves the channel. A
recorder thread writes what the loop hands off: lifecycle events (audit entries and session
states) and sample batches (session logs). Commands (``handle``) are documented in
docs/supervisor.md; arming loads the session through :mod:`server.supervisor.records`, which
applies the approval rule of :mod:`server.approvals`.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from hardware.motion import SetpointTable
from hardware.motion.builder import SetpointBuilder
from hardware.motion.setpoints import SetpointError
from hardware.supervisor.recording import SampleBatch
from hardware.supervisor.settings import RobotConfiguration
from hardware.supervisor.supervisor import Refused, Supervisor
from server.db.sessions import Database
from server.models import SessionState
from server.supervisor import records
from server.supervisor.channel import ChannelServer, CommandRefused, socket_path
from solver.hybrid import SHARED_MODEL_LOCK, shared_hybrid_model
from solver.model import build_model, posture

RESTART_REASON = "the supervisor restarted while the session ran (killed or crashed)"
# The longest close() takes to end the loop and the buses and let the recorder write what the
# loop left [s]: within the 15 s that `exo up` gives the process after its SIGTERM
# (server/cli/worker_supervisor.py), after the controlled stop's 3 s (server/cli/supervisor.py)
RECORDER_DRAIN_S = 10.0
SESSION_ENDS = {"complete", "standstill", "fault_stop"}
log = logging.getLogger(__name__)


def posture_actuators(name: str) -> np.ndarray:
    """Actuator positions (Table I order) of a named posture of the default model."""
    exo = build_model()
    with SHARED_MODEL_LOCK:
        return shared_hybrid_model(exo).actuator_positions(posture(exo, name)[7:])


class SupervisorProcess:
    """Everything ``exo supervisor`` runs; :meth:`close` ends it cleanly."""

    def __init__(self, db: Database, data_dir: Path, config: RobotConfiguration) -> None:
        self.db = db
        self.data_dir = Path(data_dir)
        self.aborted = records.abort_orphans(db, RESTART_REASON)
        start = (
            posture_actuators(config.supervisor.start_pose) if config.supervisor.simulate else None
        )
        self.supervisor = Supervisor(config, start, blf_dir=self.data_dir / "can")
        self.supervisor.configure()
        self._tables: dict[tuple[int, str], tuple[SetpointTable, records.RunnableSession]] = {}
        self._actors: dict[str, int | None] = {}
        self._stop_reason: dict[int, str] = {}
        self._closing = threading.Event()
        self._abandoned = threading.Event()  # set when close() gave up waiting for the writer
        self._writer = threading.Thread(target=self._write, name="recorder", daemon=True)
        self._writer.start()
        self.builder = SetpointBuilder()  # its process warms up while the channel serves
        self.channel = ChannelServer(socket_path(self.data_dir), self.handle, self.telemetry)

    # -- commands -----------------------------------------------------------------------
    def handle(self, command: str, args: dict[str, Any]) -> Any:
        """One channel command; supervisor refusals become CommandRefused."""
        actor = str(args.get("actor", "?"))
        self._actors[actor] = args.get("actor_id")
        try:
            if command == "status":
                return self.supervisor.status()
            if command == "preflight":
                table, _ = self._table(int(args["session_id"]))
                return self.supervisor.preflight(table).to_dict()
            if command == "arm":
                session_id = int(args["session_id"])
                table, runnable = self._table(session_id)
                report = self.supervisor.arm(session_id, table, actor)
                records.record_transition(
                    self.db,
                    session_id,
                    "supervisor.arm",
                    args.get("actor_id"),
                    {"content_hash": runnable.content_hash, "kind": runnable.kind},
                )
                return {
                    "state": self.supervisor.lifecycle.state.value,
                    "preflight": report.to_dict(),
                }
            if command == "start":
                self.supervisor.start(int(args["session_id"]), actor)
                return self.supervisor.status()
            if command in ("stop", "estop"):
                return self.supervisor.stop(actor, emergency=command == "estop")
            if command == "heartbeat":
                return {"expires_in_s": self.supervisor.heartbeat(int(args["session_id"]))}
            if command == "acknowledge":
                return self.supervisor.acknowledge(actor)
            if command == "release":
                self.supervisor.release(actor)
                return self.supervisor.status()
            if command == "pose":
                return self.pose()
        except Refused as refused:
            raise CommandRefused(refused.code, refused.message, refused.details) from refused
        except (KeyError, ValueError, TypeError) as error:
            raise CommandRefused("bad_request", f"{command}: {error!r}") from error
        raise CommandRefused("unknown_command", f"no command {command!r}")

    def _table(self, session_id: int) -> tuple[SetpointTable, records.RunnableSession]:
        runnable = records.load_runnable(self.db, session_id)
        key = (session_id, runnable.content_hash)
        if key not in self._tables:
            try:
                table = self.builder.build(
                    runnable.wearer, runnable.trajectory_file, self.supervisor.rate_hz
                )
            except SetpointError as error:
                raise CommandRefused("setpoints_failed", str(error)) from error
            self._tables = {key: (table, runnable)}  # one session's table kept at a time
        return self._tables[key]

    def pose(self) -> dict[str, Any]:
        """The measured actuator positions, the independent joints they give and the soles on
        the floor (a motion planned from this pose starts there: docs/supervisor.md)."""
        snapshot = self.supervisor.snapshot()
        with SHARED_MODEL_LOCK:  # API threads share the model
            hybrid = shared_hybrid_model(build_model())
            joints = hybrid.independent_from_actuators(snapshot.position)
        return {
            "state": self.supervisor.lifecycle.state.value,
            "actuators": dict(zip(hybrid.actuator_names, snapshot.position.tolist(), strict=True)),
            "joints": dict(zip(hybrid.independent_names, np.asarray(joints).tolist(), strict=True)),
            "soles_in_contact": list(self.supervisor.soles_in_contact()),
        }

    def telemetry(self) -> dict[str, Any]:
        """The channel's telemetry stream."""
        return self.supervisor.telemetry()

    # -- the record ---------------------------------------------------------------------
    def _write(self) -> None:
        supervisor = self.supervisor
        while not self._abandoned.is_set() and (
            not self._closing.is_set()
            or not supervisor.batches.empty()
            or not supervisor.events.empty()
        ):
            try:
                batch = supervisor.batches.get(timeout=0.05)
            except queue.Empty:
                batch = None
            if batch is not None and not self._abandoned.is_set():
                self._write_batch(batch)
            while not self._abandoned.is_set():
                try:
                    event = supervisor.events.get_nowait()
                except queue.Empty:
                    break
                self._record(event)

    def _write_batch(self, batch: SampleBatch) -> None:
        records.persist(
            f"session {batch.session_id}: a log batch",
            lambda: records.write_batch(
                self.db,
                batch.session_id,
                batch.t_start_s,
                batch.period_s,
                batch.channels,
                batch.reference,
                batch.measured,
            ),
            until=self._abandoned,
        )

    def _record(self, event: dict[str, Any]) -> None:
        kind, session_id = event["kind"], event.get("session_id")
        actor_id = self._actors.get(str(event.get("actor")))
        details = {k: v for k, v in event.items() if k not in ("kind", "session_id", "wall_s")}
        occurred_at = datetime.fromtimestamp(event["wall_s"], UTC) if "wall_s" in event else None
        if occurred_at is not None:
            details["occurred_at"] = occurred_at.isoformat()
        state, reason = None, None
        if kind == "start":
            state = SessionState.RUNNING
        elif kind == "stopping" and session_id is not None:
            self._stop_reason[session_id] = f"{event['reason']} (stop category {event['category']})"
        elif kind == "complete":
            state, reason = SessionState.COMPLETED, "completed"
        elif kind in ("standstill", "fault_stop") and session_id is not None:
            state = SessionState.ABORTED
            reason = self._stop_reason.pop(session_id, None) or str(event.get("reason"))
            if kind == "fault_stop":
                reason = f"{event['reason']} (stop category 0)"
        # whether the motion had started when the stop came (carried by the event: by the
        # time a delayed record is written, the loop may run another session)
        started = event["started"] if "started" in event else self.supervisor_started(session_id)
        if kind in ("standstill", "fault_stop") and not started:
            state = None  # a stop before start ends nothing: the session is still scheduled
        records.persist(
            f"supervisor event {kind}",
            lambda: records.record_transition(
                self.db,
                session_id,
                f"supervisor.{kind}",
                actor_id,
                details,
                state=state,
                end_reason=reason[:200] if reason else None,
                occurred_at=occurred_at,
            ),
            until=self._abandoned,
        )

    def supervisor_started(self, session_id: int | None) -> bool:
        """Whether the loop has started the motion of ``session_id``."""
        engine = self.supervisor.engine
        return bool(engine is not None and engine.session_id == session_id and engine.started)

    def close(self, drain_s: float = RECORDER_DRAIN_S) -> None:
        """Stop serving, end the loop and the buses, write what is left, all within
        ``drain_s`` [s] of the call; what the recorder has not written by then is logged
        as lost, and it takes no further record."""
        deadline = time.monotonic() + drain_s
        self.channel.close()
        self.supervisor.close()
        self._closing.set()
        self._writer.join(max(0.0, deadline - time.monotonic()))
        if self._writer.is_alive():
            self._abandoned.set()
            log.error(
                "the recorder did not finish within %.1f s: %d log batches and %d supervisor"
                " events not written, besides the record it is writing",
                drain_s,
                self.supervisor.batches.qsize(),
                self.supervisor.events.qsize(),
            )
        # a build under way (an arming: up to ARM_TIMEOUT_S) must not hold the shutdown past
        # exo up's SIGKILL: the builder process ends with this one (PR_SET_PDEATHSIG)
        self.builder.close(wait=False)
