"""The report's parts on their own: channel units, the session clock and gaps, outcomes."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pytest

from server.models import AuditEntry, SessionState
from server.reports.channels import UnknownChannel, parse_channel
from server.reports.csv_export import csv_header
from server.reports.session_data import Batch, gap_between
from server.reports.session_facts import _event, parse_outcome


def _batch(t_start_s: float, rows: int, t0_s: float | None = None) -> Batch:
    empty = np.zeros((rows, 1), dtype=np.float32)
    return Batch(0, t_start_s, 0.004, ("x",), empty, empty, t_start_s if t0_s is None else t0_s)


def test_channels_carry_their_si_units() -> None:
    assert parse_channel("right_knee_actuator.position").unit == "m"
    assert parse_channel("spine_actuator_3.velocity").unit == "m/s"
    assert parse_channel("left_ankle_motor_2.force").unit == "Nm"
    assert parse_channel("right_hip_motor_1.velocity").group == "hip"
    assert csv_header(["left_knee_actuator.force"]) == [
        "time_s",
        "left_knee_actuator.force.reference_N",
        "left_knee_actuator.force.measured_N",
    ]


def test_an_unknown_channel_is_refused_with_what_it_should_be() -> None:
    with pytest.raises(UnknownChannel) as refused:
        parse_channel("hip_right")
    assert str(refused.value) == (
        "channel 'hip_right' is not '<actuator>.<position|velocity|force>' of a Table I actuator"
    )


def test_a_late_batch_is_a_gap_and_an_early_one_is_not() -> None:
    first = _batch(0.0, 25)  # 0.1 s at 250 Hz
    assert gap_between(first, _batch(0.1, 25)) is None
    assert gap_between(first, _batch(0.06, 25)) is None  # after a stop ramp: not a gap
    gap = gap_between(first, _batch(0.3, 25))
    assert gap is not None and gap.from_s == pytest.approx(0.1)
    assert gap.duration_s == pytest.approx(0.2)


def test_outcomes_name_who_or_what_and_the_category() -> None:
    stop = parse_outcome(SessionState.ABORTED, "operator_stop by ther_a (stop category 2)")
    assert (stop.fault_class, stop.stopped_by, stop.category) == ("operator_stop", "ther_a", 2)
    fault = parse_outcome(
        SessionState.ABORTED,
        "right_knee_actuator reported a fault (stop category 0)",
        "drive_fault",
    )
    assert (fault.fault_class, fault.category, fault.stopped_by) == ("drive_fault", 0, None)
    done = parse_outcome(SessionState.COMPLETED, "completed")
    assert (done.state, done.category) == ("completed", None)


def test_a_supervisor_event_is_reported_when_it_happened_not_when_it_was_written() -> None:
    """A record written late (the database out of reach) carries ``occurred_at``; the
    report's event is at that time. An entry without it is at the entry's own time."""
    written = datetime(2026, 12, 18, 12, 0, 30, tzinfo=UTC)
    happened = datetime(2026, 12, 18, 12, 0, 2, 500_000, tzinfo=UTC)
    late = AuditEntry(
        at=written,
        action="supervisor.standstill",
        actor="",
        details={"occurred_at": happened.isoformat(), "reason": "console_heartbeat_lost"},
    )
    event = _event(late)
    assert (event.at, event.action) == (happened, "standstill")
    assert "reason console_heartbeat_lost" in event.text
    assert _event(AuditEntry(at=written, action="supervisor.arm", actor="t", details={})).at == (
        written
    )
