"""Session logs as the hardware supervisor will write them: batches of reference vs
measured samples, packed compactly, paged back over HTTP."""

from __future__ import annotations

import pytest
import service_runner
from service_harness import Service

from server.queue.worker import Worker
from server.session_logs import append_batch

CHANNELS = ["hip_right", "knee_right"]


@pytest.fixture(scope="module")
def session_id(service: Service) -> int:
    """A scheduled session of ther_a's patient, with 3 log batches of 100 samples."""
    with service.login("ther_a") as client:
        patient = client.post(
            "/patients", json={"code": "LOG-1", "height_m": 1.8, "body_mass_kg": 82}
        ).json()
        job_id = client.post("/motions", json={"patient_id": patient["id"], "type": "walk"}).json()[
            "job_id"
        ]
        db = service.database()
        Worker(db, service.settings, runner=service_runner.run_motion).run_one()
        trajectory = client.get(
            f"/trajectories/{client.get(f'/jobs/{job_id}').json()['trajectory_id']}"
        ).json()
        client.post(
            f"/trajectories/{trajectory['id']}/approval",
            json={"content_hash": trajectory["content_hash"]},
        ).raise_for_status()
        therapy = client.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()
    for batch in range(3):
        with db.transaction() as session:
            append_batch(
                session,
                therapy["id"],
                t_start_s=batch * 0.1,
                period_s=0.001,
                channels=CHANNELS,
                reference=[[0.01 * i, -0.02 * i] for i in range(100)],
                measured=[[0.01 * i + 0.001, -0.02 * i] for i in range(100)],
            )
    db.dispose()
    return therapy["id"]


def test_logs_come_back_in_order_and_paged(service: Service, session_id: int) -> None:
    with service.login("ther_a") as client:
        page = client.get(f"/sessions/{session_id}/logs", params={"limit": 2}).json()
        assert [b["batch_seq"] for b in page["batches"]] == [0, 1]
        assert page["next_after_seq"] == 1
        rest = client.get(
            f"/sessions/{session_id}/logs", params={"after_seq": 1, "limit": 2}
        ).json()
    assert [b["batch_seq"] for b in rest["batches"]] == [2] and rest["next_after_seq"] is None
    batch = page["batches"][1]
    assert batch["channels"] == CHANNELS and batch["t_start_s"] == pytest.approx(0.1)
    assert len(batch["reference"]) == len(batch["measured"]) == 100
    assert batch["reference"][50] == pytest.approx([0.5, -1.0], rel=1e-6)
    assert batch["measured"][50][0] == pytest.approx(0.501, rel=1e-6)


def test_other_therapists_cannot_read_the_logs(service: Service, session_id: int) -> None:
    with service.login("ther_b") as other:
        assert other.get(f"/sessions/{session_id}/logs").status_code == 404


def test_mismatched_batches_are_refused(service: Service, session_id: int) -> None:
    db = service.database()
    with pytest.raises(ValueError, match="must match"), db.transaction() as session:
        append_batch(
            session,
            session_id,
            t_start_s=1.0,
            period_s=0.001,
            channels=CHANNELS,
            reference=[[0.0, 0.0]],
            measured=[],
        )
    db.dispose()
