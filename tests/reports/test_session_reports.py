"""Reports and exports of real sessions on the simulated robot, read back with independent
tools; role checks, audit, gaps, reproducibility, patient export and deletion."""

from __future__ import annotations

import csv
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import can
import httpx
import numpy as np
import pytest
from mcap.reader import make_reader
from report_reading import REPORTS_DIR, logs_of, pdf_text, render_pages, tracking_from_logs
from report_world import (
    FASTEST_HZ,
    LONGEST_S,
    World,
    logged_batches,
    longest_batches,
    recorded_session,
)
from sqlalchemy import func, select

from server.models import AuditEntry, SessionLog
from server.reports.session_pdf import milli
from server.reports.tracking import read_signals

pytestmark = pytest.mark.slow
HERE = Path(__file__).resolve().parent
# A report renders four figures: seconds on an idle machine, tens of them on a loaded one.
PDF_TIMEOUT_S = 120


def get_pdf(client: httpx.Client, path: str) -> httpx.Response:
    """GET a report, waiting as long as a loaded machine needs to render it."""
    return client.get(path, timeout=PDF_TIMEOUT_S)


GROUPS = ("knee", "hip", "ankle", "spine")


def test_the_report_names_patient_motion_groups_and_the_numbers_of_the_logs(
    world: World, tmp_path: Path
) -> None:
    with world.service.login("ther_a") as client:
        answer = get_pdf(client, f"/sessions/{world.completed}/report.pdf")
        expected = tracking_from_logs(client, world.completed)
    assert answer.status_code == 200 and answer.headers["content-type"] == "application/pdf"
    text = pdf_text(answer.content, tmp_path)
    assert "REP-7" in text and "sit" in text and "COMPLETED" in text
    assert "ther_a" in text and world.trajectory["content_hash"] in text
    for group in GROUPS:
        assert f"{group} actuators" in text
    lines = text.splitlines()
    for actuator, (rms, peak, at_s) in expected.items():
        unit = "m" if "knee" in actuator or "spine" in actuator else "rad"
        row = next(line for line in lines if line.split()[:1] == [actuator])
        assert milli(rms, unit)[0] in row.split(), (actuator, row)
        assert milli(peak, unit)[0] in row.split(), (actuator, row)
        assert f"{at_s:.2f}" in row.split(), (actuator, row)
    pages = render_pages(answer.content, REPORTS_DIR / "session-report", dpi=110)
    assert len(pages) >= 3 and all(p.stat().st_size > 10_000 for p in pages)


def test_a_stopped_session_says_who_stopped_it_and_the_category(
    world: World, tmp_path: Path
) -> None:
    """The therapist stops it after 0.8 s; a loaded machine's loop may overrun first and stop
    it by ``loop_deadline``: the report says whichever the supervisor recorded."""
    with world.service.login("ther_a") as client:
        reason = client.get(f"/sessions/{world.stopped}").json()["end_reason"]
        text = pdf_text(
            get_pdf(client, f"/sessions/{world.stopped}/report.pdf").content,
            tmp_path,
        )
    category = re.search(r"stop category (\d)", reason)
    assert category is not None, reason
    assert "ABORTED" in text and f"reason: {reason}" in text
    assert f"stop category {category.group(1)}" in text
    if reason.startswith("operator_stop by "):
        assert "by operator_stop (stopped by ther_a)" in text
    assert "stopping" in text and "standstill" in text  # the events timeline


def test_the_same_session_gives_the_same_pdf(world: World) -> None:
    with world.service.login("ther_a") as client:
        first = get_pdf(client, f"/sessions/{world.stopped}/report.pdf").content
        second = get_pdf(client, f"/sessions/{world.stopped}/report.pdf").content
        progress = [
            get_pdf(client, f"/patients/{world.patient}/progress.pdf").content for _ in "ab"
        ]
    assert first == second and progress[0] == progress[1]


def test_a_session_that_never_ran_is_refused_with_a_sentence(world: World) -> None:
    with world.service.login("ther_a") as client:
        for route in ("report.pdf", "export.csv", "export.mcap"):
            answer = client.get(f"/sessions/{world.never_ran}/{route}")
            assert answer.status_code == 409, route
            assert answer.json()["detail"] == (
                f"session {world.never_ran} has never run: there is nothing recorded to report"
            )
        blf = client.get(f"/sessions/{world.never_ran}/can.blf")
        assert blf.status_code == 404 and "recorded no CAN traffic" in blf.json()["detail"]
        progress = client.get(f"/patients/{world.empty_patient}/progress.pdf")
        assert (
            progress.status_code == 409 and "no completed or stopped" in progress.json()["detail"]
        )


def test_csv_round_trip(world: World) -> None:
    with world.service.login("engineer") as engineer, world.service.login("ther_a") as client:
        answer = engineer.get(f"/sessions/{world.completed}/export.csv")
        channels, time_s, reference, measured = logs_of(client, world.completed)
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(answer.text)))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    assert header[0] == "time_s"
    assert "right_knee_actuator.position.reference_m" in header
    assert "right_hip_motor_1.velocity.measured_rad_per_s" in header
    assert "left_ankle_motor_2.force.measured_Nm" in header
    np.testing.assert_allclose(values[:, 0], time_s, rtol=1e-8)
    for j, name in enumerate(channels):
        column = header.index(next(h for h in header if h.startswith(f"{name}.reference_")))
        stored = np.float32  # the logs keep float32: 9 digits read back to the same float32
        assert np.array_equal(stored(values[:, column]), stored(reference[:, j])), name
        assert np.array_equal(stored(values[:, column + 1]), stored(measured[:, j])), name


def test_mcap_reads_back_with_the_same_samples(world: World) -> None:
    with world.service.login("engineer") as engineer, world.service.login("ther_a") as client:
        answer = engineer.get(f"/sessions/{world.stopped}/export.mcap")
        channels, time_s, reference, measured = logs_of(client, world.stopped)
    reader = make_reader(io.BytesIO(answer.content))
    summary = reader.get_summary()
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == {
        "/actuators/reference",
        "/actuators/measured",
        "/supervisor/events",
        "/supervisor/state",
        "/trajectory/joints",
    }
    assert {c.message_encoding for c in topics.values()} == {"json"}
    assert {s.encoding for s in summary.schemas.values()} == {"jsonschema"}
    samples = {"/actuators/reference": [], "/actuators/measured": []}
    events = []
    for _schema, channel, message in reader.iter_messages():
        data = json.loads(message.data)
        if channel.topic in samples:
            samples[channel.topic].append(data)
        elif channel.topic == "/supervisor/events":
            events.append(data["action"])
    knee = channels.index("right_knee_actuator.position")
    hip_force = channels.index("left_hip_motor_3.force")
    got = sorted(samples["/actuators/measured"], key=lambda d: d["t_s"])
    order = np.argsort(time_s, kind="stable")
    assert len(got) == len(time_s)
    assert [d["position"]["right_knee_actuator"] for d in got] == measured[order, knee].tolist()
    assert [d["force"]["left_hip_motor_3"] for d in got] == measured[order, hip_force].tolist()
    ref = sorted(samples["/actuators/reference"], key=lambda d: d["t_s"])
    assert [d["position"]["right_knee_actuator"] for d in ref] == reference[order, knee].tolist()
    steps = [events.index(e) for e in ("arm", "start", "stopping", "standstill")]
    assert steps == sorted(steps), events
    metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert metadata["session"]["content_hash"] == world.trajectory["content_hash"]


def test_the_can_log_reads_back_frame_for_frame(world: World, tmp_path: Path) -> None:
    on_disk = world.service.data_dir / "can" / f"session-{world.completed}.blf"
    with world.service.login("engineer") as engineer, world.service.login("ther_a") as client:
        answer = engineer.get(f"/sessions/{world.completed}/can.blf")
        old_name = client.get(f"/sessions/{world.completed}/can-log")
    assert answer.status_code == 200 and answer.content == on_disk.read_bytes()
    assert old_name.content == answer.content
    downloaded = tmp_path / "session.blf"
    downloaded.write_bytes(answer.content)

    def frames(path: Path) -> list[tuple[float, int, bytes]]:
        return [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in can.LogReader(str(path))]

    read = frames(downloaded)
    assert len(read) > 1000 and read == frames(on_disk)


def test_the_progress_report_lists_both_sessions(world: World, tmp_path: Path) -> None:
    with world.service.login("ther_a") as client:
        answer = get_pdf(client, f"/patients/{world.patient}/progress.pdf")
    assert answer.status_code == 200
    text = pdf_text(answer.content, tmp_path)
    assert "REP-7" in text and "2 ended: 1 completed, 1 stopped" in text

    def rows_of(session_id: int) -> list[list[str]]:
        return [line.split() for line in text.splitlines() if line.split()[:1] == [str(session_id)]]

    assert any("completed" in row and "100" in row for row in rows_of(world.completed))
    assert any("stopped" in row for row in rows_of(world.stopped))
    render_pages(answer.content, REPORTS_DIR / "progress-report", dpi=80)


@pytest.mark.parametrize(
    ("route", "engineer"),
    [
        ("/sessions/{completed}/report.pdf", 403),
        ("/patients/{patient}/progress.pdf", 403),
        ("/sessions/{completed}/export.csv", 200),
        ("/sessions/{completed}/export.mcap", 200),
        ("/sessions/{completed}/can.blf", 200),
    ],
)
def test_who_reads_what(world: World, route: str, engineer: int) -> None:
    url = route.format(completed=world.completed, patient=world.patient)
    expected = {"ther_a": 200, "ther_b": 404, "engineer": engineer, "admin": 403}
    got = {}
    for name in expected:
        with world.service.login(name) as client:
            got[name] = client.get(url, timeout=PDF_TIMEOUT_S).status_code
    got["anonymous"] = httpx.get(f"{world.service.url}/api/v1{url}").status_code
    assert got == {**expected, "anonymous": 401}


def test_every_read_is_audited(world: World) -> None:
    with world.service.login("engineer") as engineer:
        engineer.get(f"/sessions/{world.stopped}/export.csv").raise_for_status()
    entries, after = [], 0
    with world.service.login("admin") as admin:
        while page := admin.get("/audit", params={"after_id": after, "limit": 1000}).json():
            entries += page
            after = page[-1]["id"]
        assert admin.get("/audit/verify").json()["ok"]
    reads = [(e["action"], e["actor"], e["target"], e["details"].get("format")) for e in entries]
    assert ("export.session", "engineer", f"session:{world.stopped}", "csv") in reads
    assert ("report.session", "ther_a", f"session:{world.completed}", "pdf") in reads


def test_a_gap_in_the_logs_is_shown_not_bridged(world: World, tmp_path: Path) -> None:
    stored = logged_batches(world.service, world.completed)
    lost = stored[5]
    session_id = recorded_session(
        world.service, world.completed, iter(stored[:5] + stored[6:])
    )  # batch 5 lost, as by a killed writer
    db = world.service.database()
    try:
        signals = read_signals(db, session_id)
    finally:
        db.dispose()
    gap_s = len(lost[2]) * lost[1]
    assert [(g.from_s, g.duration_s) for g in signals.gaps] == [
        (pytest.approx(lost[0]), pytest.approx(gap_s))
    ]
    broken = np.flatnonzero(np.isnan(signals.measured[:, 0]))
    assert len(broken) == 1  # the curve is cut once, at the gap
    assert signals.time_s[broken[0]] == pytest.approx(lost[0])
    with world.service.login("ther_a") as client:
        text = pdf_text(
            get_pdf(client, f"/sessions/{session_id}/report.pdf").content,
            tmp_path,
        )
        csv_times = np.loadtxt(
            io.StringIO(client.get(f"/sessions/{session_id}/export.csv").text),
            delimiter=",",
            skiprows=1,
            usecols=0,
        )
    assert re.search(rf"Gaps in the log\s+{gap_s:.2f} s from {lost[0]:.2f} s", text), text
    assert np.diff(csv_times).max() == pytest.approx(gap_s + lost[1])


MEMORY_BOUND_BYTES = {"csv": 12 * 2**20, "mcap": 24 * 2**20, "pdf": 48 * 2**20}


def test_the_longest_session_exports_within_the_memory_bound(world: World) -> None:
    width = len(logged_batches(world.service, world.completed)[0][2][0])
    session_id = recorded_session(world.service, world.completed, longest_batches(width))
    measured = {}
    for kind, bound in MEMORY_BOUND_BYTES.items():
        run = subprocess.run(
            [
                sys.executable,
                str(HERE / "export_memory.py"),
                str(world.service.data_dir),
                str(session_id),
                kind,
            ],
            check=True,
            capture_output=True,
            text=True,
            env=world.service.env,
        )
        measured[kind] = json.loads(run.stdout)
        print(kind, measured[kind])  # the figures docs/reports.md quotes (pytest -s)
        assert measured[kind]["peak_growth_bytes"] < bound, (kind, measured[kind])
    for kind in ("csv", "mcap"):  # each file is larger than its bound: it was streamed
        assert measured[kind]["bytes"] > MEMORY_BOUND_BYTES[kind], (kind, measured[kind])
    assert measured["csv"]["bytes"] > LONGEST_S * FASTEST_HZ * width * 2 * 8


def test_the_patient_export_carries_the_clinical_record(world: World) -> None:
    with world.service.login("ther_a") as client:
        exported = client.get(f"/patients/{world.patient}/export").json()
        rows = len(logs_of(client, world.completed)[1])
    sessions = {s["id"]: s for s in exported["sessions"]}
    completed = sessions[world.completed]
    assert completed["state"] == "completed" and completed["started_at"]
    assert completed["logs"]["rows"] == rows
    assert [e["action"] for e in completed["events"]][:3] == [
        "supervisor.arm",
        "supervisor.arm",
        "supervisor.start",
    ]
    assert completed["files"]["report"] == f"/api/v1/sessions/{world.completed}/report.pdf"
    assert sessions[world.stopped]["state"] == "aborted"
    assert "stop category" in sessions[world.stopped]["end_reason"]


def test_deleting_the_patient_deletes_the_clinical_data_and_keeps_the_trail(world: World) -> None:
    """Last in this module: the world's patient is gone after it."""
    can_logs = [
        world.service.data_dir / "can" / f"session-{s}.blf"
        for s in (world.completed, world.stopped)
    ]
    assert all(path.is_file() for path in can_logs)
    with world.service.login("ther_a") as client:
        assert client.delete(f"/patients/{world.patient}").status_code == 204
        assert get_pdf(client, f"/sessions/{world.completed}/report.pdf").status_code == 404
    assert not any(path.exists() for path in can_logs)
    db = world.service.database()
    try:
        with db.session("read") as session:
            left = session.scalar(
                select(func.count(SessionLog.id)).where(
                    SessionLog.session_id.in_((world.completed, world.stopped))
                )
            )
            trail = session.scalars(
                select(AuditEntry.action).where(AuditEntry.target == f"session:{world.stopped}")
            ).all()
    finally:
        db.dispose()
    assert left == 0
    assert "supervisor.start" in trail and "report.session" in trail  # pseudonymous: ids only
    with world.service.login("admin") as admin:
        assert admin.get("/audit/verify").json()["ok"]
