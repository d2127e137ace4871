"""Reports and exports of real sessions on the simulated robot, read back with independent
tools; role checks, audit, gaps, reproducibility, patient export and deletion."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import can
import httpx
import numpy as np
import pytest
from mcap.reader import make_reader
from report_reading import REPORTS_DIR, logs_of, pdf_text, render_pages, tracking_from_logs
from report_world import World

from server.reports.session_pdf import milli

pytestmark = pytest.mark.slow
GROUPS = ("knee", "hip", "ankle", "spine")


def test_the_report_names_patient_motion_groups_and_the_numbers_of_the_logs(
    world: World, tmp_path: Path
) -> None:
    with world.service.login("ther_a") as client:
        answer = client.get(f"/sessions/{world.completed}/report.pdf")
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
    with world.service.login("ther_a") as client:
        text = pdf_text(client.get(f"/sessions/{world.stopped}/report.pdf").content, tmp_path)
    assert "ABORTED" in text and "operator_stop" in text
    assert "stopped by ther_a" in text and "stop category 2" in text
    assert "stopping" in text and "standstill" in text  # the events timeline


def test_the_same_session_gives_the_same_pdf(world: World) -> None:
    with world.service.login("ther_a") as client:
        first = client.get(f"/sessions/{world.stopped}/report.pdf").content
        second = client.get(f"/sessions/{world.stopped}/report.pdf").content
        progress = [client.get(f"/patients/{world.patient}/progress.pdf").content for _ in "ab"]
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
        assert np.array_equal(values[:, column], reference[:, j]), name
        assert np.array_equal(values[:, column + 1], measured[:, j]), name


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
    assert [e for e in events if e in ("arm", "start", "stopping", "standstill")] == [
        "arm",
        "start",
        "stopping",
        "standstill",
    ]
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
        answer = client.get(f"/patients/{world.patient}/progress.pdf")
    assert answer.status_code == 200
    text = pdf_text(answer.content, tmp_path)
    assert "REP-7" in text and "2 ended: 1 completed, 1 stopped" in text
    rows = {
        line.split()[0]: line.split()
        for line in text.splitlines()
        if line.split()[:1] in ([str(world.completed)], [str(world.stopped)])
    }
    assert "completed" in rows[str(world.completed)] and "100" in rows[str(world.completed)]
    assert "stopped" in rows[str(world.stopped)]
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
            got[name] = client.get(url).status_code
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
