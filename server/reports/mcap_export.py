"""A session as an MCAP file (JSON messages described by JSON Schema: Foxglove opens it),
streamed: the writer's output is handed on after every log batch, and the writer itself
holds at most one chunk (``CHUNK_BYTES``) before compressing and writing it.

Topics (docs/reports.md): ``/actuators/reference`` and ``/actuators/measured``
(``exo.ActuatorSamples``: ``t_s``, then ``position``, ``velocity``, ``force`` keyed by
actuator, in [m | rad], [m/s | rad/s], [N | Nm]), ``/supervisor/events`` (``exo.Event``:
each audited transition), ``/supervisor/state`` (``exo.State``: the state after it) and
``/trajectory/joints`` (``exo.JointPositions``: the planned independent joints at every node
[m | rad]). Log times are nanoseconds since the Unix epoch: the session's start plus the
motion time for samples and nodes, the audit time for events.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from datetime import datetime
from typing import Any

from mcap.writer import CompressionType, Writer

from server.db.sessions import Database
from server.reports.channels import parse_channel
from server.reports.session_data import iter_batches, log_extent
from server.reports.session_facts import SessionFacts

CHUNK_BYTES = 256 * 1024
QUANTITIES = ("position", "velocity", "force")
TOPICS = {
    "reference": "/actuators/reference",
    "measured": "/actuators/measured",
    "events": "/supervisor/events",
    "state": "/supervisor/state",
    "joints": "/trajectory/joints",
}


class _Drain:
    """A write-only stream whose bytes are taken out as they come (the writer asks ``tell``)."""

    def __init__(self) -> None:
        self._parts: list[bytes] = []
        self._position = 0

    def write(self, data: bytes) -> int:
        self._parts.append(bytes(data))
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered here."""

    def take(self) -> bytes:
        data, self._parts = b"".join(self._parts), []
        return data


def _numbers(names: Sequence[str], unit_of: dict[str, str], quantity: str) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {
            name: {"type": "number", "description": unit_of[f"{name}.{quantity}"]} for name in names
        },
    }


def samples_schema(actuators: Sequence[str], channels: Sequence[str]) -> dict[str, Any]:
    """JSON Schema of ``exo.ActuatorSamples`` for these actuators (units as descriptions)."""
    unit_of = {name: parse_channel(name).unit for name in channels}
    return {
        "title": "exo.ActuatorSamples",
        "type": "object",
        "properties": {
            "t_s": {"type": "number", "description": "motion time [s]"},
            **{q: _numbers(actuators, unit_of, q) for q in QUANTITIES},
        },
    }


EVENT_SCHEMA = {
    "title": "exo.Event",
    "type": "object",
    "properties": {
        "action": {"type": "string"},
        "actor": {"type": "string"},
        "state": {"type": "string", "description": "supervisor state after the event"},
        "details": {"type": "string", "description": "the audit entry's details, as JSON"},
    },
}
STATE_SCHEMA = {"title": "exo.State", "type": "object", "properties": {"state": {"type": "string"}}}


def joints_schema(joints: Sequence[str]) -> dict[str, Any]:
    """JSON Schema of ``exo.JointPositions``."""
    return {
        "title": "exo.JointPositions",
        "type": "object",
        "properties": {
            "t_s": {"type": "number", "description": "motion time [s]"},
            "positions": {
                "type": "object",
                "properties": {name: {"type": "number"} for name in joints},
                "description": "independent joints [m | rad]",
            },
        },
    }


def _ns(at: datetime) -> int:
    return round(at.timestamp() * 1e9)


def _json(value: Any) -> bytes:
    return json.dumps(value, separators=(",", ":")).encode()


def stream_mcap(db: Database, facts: SessionFacts) -> Iterator[bytes]:
    """The MCAP file in pieces: header, schemas, events, planned joints, then the samples
    batch by batch, then the summary."""
    sink = _Drain()
    writer = Writer(sink, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
    writer.start(profile="", library="recupera-exo")
    channels = log_extent(db, facts.session_id).channels
    actuators = tuple(dict.fromkeys(name.rpartition(".")[0] for name in channels))

    def channel(topic: str, schema: dict[str, Any]) -> int:
        schema_id = writer.register_schema(schema["title"], "jsonschema", _json(schema))
        return writer.register_channel(topic, "json", schema_id)

    ids = {
        key: channel(TOPICS[key], samples_schema(actuators, channels))
        for key in ("reference", "measured")
    }
    ids["events"] = channel(TOPICS["events"], EVENT_SCHEMA)
    ids["state"] = channel(TOPICS["state"], STATE_SCHEMA)
    ids["joints"] = channel(TOPICS["joints"], joints_schema(facts.motion.joint_names))
    base = facts.started_at or facts.date
    writer.add_metadata(
        "session",
        {
            "session_id": str(facts.session_id),
            "patient_id": str(facts.patient_id),
            "motion": facts.kind,
            "content_hash": facts.content_hash,
            "outcome": facts.outcome.reason,
            "started_at": base.isoformat(),
        },
    )
    for seq, event in enumerate(facts.events):
        at, details = _ns(event.at), event.details
        state = str(details.get("state", ""))
        message = {
            "action": event.action,
            "actor": event.actor,
            "state": state,
            "details": json.dumps(details, sort_keys=True),
        }
        writer.add_message(ids["events"], at, _json(message), at, seq)
        writer.add_message(ids["state"], at, _json({"state": state}), at, seq)
    motion = facts.motion
    start_ns = _ns(base)
    for k, t in enumerate(motion.time_s):
        positions = {name: float(motion.q[k, 7 + j]) for j, name in enumerate(motion.joint_names)}
        at = start_ns + round(float(t) * 1e9)
        writer.add_message(
            ids["joints"], at, _json({"t_s": float(t), "positions": positions}), at, k
        )
    yield sink.take()
    columns = {q: [channels.index(f"{a}.{q}") for a in actuators] for q in QUANTITIES}
    sequence = 0
    for batch in iter_batches(db, facts.session_id):
        times = batch.time_s.tolist()
        for side in ("reference", "measured"):
            values = batch.reference if side == "reference" else batch.measured
            parts = {q: values[:, columns[q]].tolist() for q in QUANTITIES}
            for i, t in enumerate(times):
                message = {"t_s": t} | {
                    q: dict(zip(actuators, parts[q][i], strict=True)) for q in QUANTITIES
                }
                at = start_ns + round(t * 1e9)
                writer.add_message(ids[side], at, _json(message), at, sequence + i)
        sequence += len(times)
        yield sink.take()
    writer.finish()
    yield sink.take()
