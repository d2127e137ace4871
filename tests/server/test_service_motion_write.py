"""POST /motions's write on SQLite and PostgreSQL: the one-statement check (assignment and
job quota) and the answer made from the inserted values, not read back."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import httpx
import pytest
from service_harness import Service
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.api.routes.motions import _check_write
from server.errors import NotFound, TooManyJobs
from server.models import Job, JobState, MotionRequest, User


def _user(session: Session, username: str) -> User:
    return session.scalars(select(User).where(User.username == username)).one()


def _active_jobs(session: Session, user: User) -> int:
    """Queued or running jobs of ``user``, counted independently of the route."""
    return session.scalar(
        select(func.count())
        .select_from(Job)
        .join(MotionRequest, Job.motion_request_id == MotionRequest.id)
        .where(
            MotionRequest.requested_by_id == user.id,
            Job.state.in_([JobState.QUEUED, JobState.RUNNING]),
        )
    )


_CODES = itertools.count(1)


@pytest.fixture
def patient(queue_server: Service) -> Iterator[tuple[httpx.Client, int]]:
    """ther_a's client and a patient of ther_a's with two queued jobs of ther_a, beside a
    cancelled job of ther_a's and a queued one of ther_b's on ther_b's own patient (neither
    counts against ther_a's quota)."""
    client, other = queue_server.login("ther_a"), queue_server.login("ther_b")

    def new_patient(who: httpx.Client) -> int:
        body = {"code": f"W-{next(_CODES)}", "height_m": 1.7, "body_mass_kg": 70}
        return who.post("/patients", json=body).raise_for_status().json()["id"]

    def queue(who: httpx.Client, patient_id: int, kind: str) -> dict:
        made = who.post("/motions", json={"patient_id": patient_id, "type": kind})
        return made.raise_for_status().json()

    patient_id = new_patient(client)
    for kind in ("sit", "stand"):
        queue(client, patient_id, kind)
    cancelled = queue(client, patient_id, "sit")
    client.post(f"/jobs/{cancelled['job_id']}/cancel").raise_for_status()
    queue(other, new_patient(other), "sit")
    other.close()
    yield client, patient_id
    client.close()


def test_the_write_check_refuses_an_unassigned_patient_and_counts_the_quota(
    queue_server: Service, patient: tuple[httpx.Client, int]
) -> None:
    _, patient_id = patient
    db = queue_server.database()
    try:
        with db.transaction("write") as session:
            owner, other = _user(session, "ther_a"), _user(session, "ther_b")
            active = _active_jobs(session, owner)
            assert active >= 2
            assert session.scalar(select(func.count()).select_from(Job)) >= active + 2
            _check_write(session, owner, patient_id, active + 1)  # within the quota: passes
            with pytest.raises(TooManyJobs, match=f"{active} jobs queued or running"):
                _check_write(session, owner, patient_id, active)
            with pytest.raises(NotFound):  # ther_b is not the patient's therapist
                _check_write(session, other, patient_id, 1_000_000)
            with pytest.raises(NotFound):  # no such patient
                _check_write(session, owner, 987_654, 1_000_000)
            with pytest.raises(NotFound):  # not the caller's patient wins over a full quota
                _check_write(session, other, patient_id, 0)
    finally:
        db.dispose()


def test_the_answer_is_what_was_stored(
    queue_server: Service, patient: tuple[httpx.Client, int]
) -> None:
    """The POST's answer, made from the inserted values, equals the rows read back."""
    client, patient_id = patient
    body = {"patient_id": patient_id, "type": "walk", "params": {"steps": 2, "backend": "fddp"}}
    made = client.post("/motions", json=body)
    assert made.status_code == 201, made.text
    answer = made.json()
    assert answer == client.get(f"/motions/{answer['id']}").raise_for_status().json()
    assert answer["params"] == body["params"] and answer["job_state"] == "queued"
    job = client.get(f"/jobs/{answer['job_id']}").raise_for_status().json()
    assert job["state"] == "queued" and job["attempts"] == 0
