"""Bad input: 4xx naming the field and reason, 413 for oversize bodies, 404 for unknown ids,
no mass assignment, and nothing half-written when a request fails."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator

import httpx
import pytest
import service_runner
from service_harness import Service, prepare_service
from sqlalchemy import func, select

from server.models import Approval, Job, MotionRequest, Patient
from server.queue.worker import Worker
from server.settings import DEFAULT_PARAMS_CHECKER as DEFAULT_CHECKER


@pytest.fixture(scope="module")
def client(service: Service) -> Iterator[httpx.Client]:
    with service.login("ther_a") as therapist:
        yield therapist


@pytest.fixture(scope="module")
def patient_id(client: httpx.Client) -> int:
    body = {"code": "VAL-1", "height_m": 1.65, "body_mass_kg": 58.0}
    return client.post("/patients", json=body).raise_for_status().json()["id"]


def _solved_trajectory(
    service: Service, client: httpx.Client, patient_id: int, **params: object
) -> dict:
    job_id = client.post(
        "/motions", json={"patient_id": patient_id, "type": "sit", "params": {"steps": 1, **params}}
    ).json()["job_id"]
    db = service.database()
    Worker(db, service.settings, runner=service_runner.run_motion).run_one()
    db.dispose()
    job = client.get(f"/jobs/{job_id}").json()
    return client.get(f"/trajectories/{job['trajectory_id']}").json()


def _count(service: Service, model: type) -> int:
    db = service.database()
    with db.session() as session:
        n = session.scalar(select(func.count()).select_from(model))
    db.dispose()
    return n


@pytest.mark.parametrize(
    "body, field, reason",
    [
        ({"code": "P-2", "height_m": 3.5, "body_mass_kg": 70}, "height_m", "less than or equal"),
        ({"code": "P-2", "height_m": 1.7, "body_mass_kg": -1}, "body_mass_kg", "greater than"),
        ({"code": "Jane Doe", "height_m": 1.7, "body_mass_kg": 70}, "code", "pattern"),
        ({"height_m": 1.7, "body_mass_kg": 70}, "code", "Field required"),
    ],
)
def test_patient_fields_are_validated_with_field_and_reason(
    client: httpx.Client, body: dict, field: str, reason: str
) -> None:
    answer = client.post("/patients", json=body)
    assert answer.status_code == 422
    [error] = answer.json()["detail"]
    assert error["loc"] == ["body", field] and reason in error["msg"]


@pytest.mark.parametrize(
    "extra, field, reason",
    [
        ({"approved": True}, ["body", "approved"], "Extra inputs are not permitted"),
        ({"params": {"limits": 5}}, ["body", "params"], "'limits' is not a request parameter"),
        ({"params": {"backend": "magic"}}, ["body", "params"], "backend must be"),
        ({"type": "jump"}, ["body", "type"], "Input should be 'sit', 'stand' or 'walk'"),
    ],
)
def test_no_mass_assignment_and_checked_motion_requests(
    client: httpx.Client, patient_id: int, extra: dict, field: list, reason: str
) -> None:
    answer = client.post("/motions", json={"patient_id": patient_id, "type": "stand", **extra})
    assert answer.status_code == 422
    [error] = answer.json()["detail"]
    assert error["loc"] == field and reason in error["msg"]


@pytest.mark.parametrize("declared", [True, False], ids=["content-length", "chunked"])
def test_oversize_payloads_are_413(service: Service, client: httpx.Client, declared: bool) -> None:
    blob = b"x" * (service.settings.payload_limit_bytes + 1)
    content = blob if declared else iter([blob[:1000], blob[1000:]])
    answer = client.post("/patients", content=content, headers={"content-type": "application/json"})
    assert answer.status_code == 413 and answer.json()["code"] == "request_entity_too_large"


@pytest.mark.parametrize(
    "path",
    [
        "/patients/9999",
        "/motions/9999",
        "/jobs/9999",
        "/jobs/9999/events",
        "/trajectories/9999",
        "/trajectories/9999/file",
        "/trajectories/9999/series",
        "/sessions/9999",
        "/sessions/9999/logs",
    ],
)
def test_unknown_ids_are_404(client: httpx.Client, path: str) -> None:
    answer = client.get(path)
    assert answer.status_code == 404 and answer.json()["code"] == "not_found"


def test_failed_requests_write_nothing(
    service: Service, client: httpx.Client, patient_id: int
) -> None:
    before = {m: _count(service, m) for m in (Patient, MotionRequest, Job, Approval)}
    duplicate = client.post(
        "/patients", json={"code": "VAL-1", "height_m": 1.7, "body_mass_kg": 70}
    )
    assert duplicate.status_code == 409 and duplicate.json()["field"] == "code"
    with service.login("ther_b") as other:
        assert (
            other.post("/motions", json={"patient_id": patient_id, "type": "sit"}).status_code
            == 404
        )
    assert {m: _count(service, m) for m in before} == before


def test_approval_needs_the_current_hash_and_passed_validation(
    service: Service, client: httpx.Client, patient_id: int
) -> None:
    failed = _solved_trajectory(service, client, patient_id, fail_validation=True)
    assert failed["validation_passed"] is False
    answer = client.post(
        f"/trajectories/{failed['id']}/approval", json={"content_hash": failed["content_hash"]}
    )
    assert answer.status_code == 409 and "validation" in answer.json()["detail"]

    good = _solved_trajectory(service, client, patient_id)
    wrong = client.post(f"/trajectories/{good['id']}/approval", json={"content_hash": "a" * 64})
    assert wrong.status_code == 409 and wrong.json()["field"] == "content_hash"
    assert client.post("/sessions", json={"trajectory_id": good["id"]}).status_code == 409
    approvals = _count(service, Approval)
    ok = client.post(
        f"/trajectories/{good['id']}/approval", json={"content_hash": good["content_hash"]}
    )
    assert ok.status_code == 201 and _count(service, Approval) == approvals + 1


def test_a_changed_trajectory_is_no_longer_approved(
    service: Service, client: httpx.Client, patient_id: int
) -> None:
    trajectory = _solved_trajectory(service, client, patient_id)
    client.post(
        f"/trajectories/{trajectory['id']}/approval",
        json={"content_hash": trajectory["content_hash"]},
    ).raise_for_status()
    assert client.get(f"/trajectories/{trajectory['id']}").json()["approved"] is True
    database = service.settings.resolved_database_url.removeprefix("sqlite:///")
    with sqlite3.connect(database) as conn:
        conn.execute(
            "UPDATE trajectories SET file = CAST(file || x'00' AS BLOB) WHERE id = ?",
            (trajectory["id"],),
        )
    changed = client.get(f"/trajectories/{trajectory['id']}").json()
    assert changed["approved"] is False and changed["content_hash"] != trajectory["content_hash"]
    refused = client.post("/sessions", json={"trajectory_id": trajectory["id"]})
    assert refused.status_code == 409 and "not approved" in refused.json()["detail"]


def _raw_post(client: httpx.Client, path: str, body: str, *, auth: bool = True) -> httpx.Response:
    headers = {"content-type": "application/json"}
    if not auth:
        headers["Authorization"] = ""
    return client.post(path, content=body, headers=headers)


@pytest.mark.parametrize(
    "path, body, field",
    [
        ("/auth/login", '{"username": "a", "password": NaN}', "password"),
        ("/auth/login", '{"username": "a", "password": "x", "z": Infinity}', "z"),
        ("/auth/login", '{"username": "a\\u0000b", "password": "x"}', "username"),
        ("/patients", '{"code": "P-9", "height_m": NaN, "body_mass_kg": 70}', "height_m"),
        ("/motions", '{"patient_id": 1, "type": "stand", "params": {"x": NaN}}', "params"),
        ("/motions", '{"patient_id": 1, "type": "stand", "params": {"x": -Infinity}}', "params"),
        ("/motions", '{"patient_id": 1, "type": "stand", "params": {"t": "a\\u0000"}}', "params"),
        ("/sessions", '{"trajectory_id": 1, "scheduled_for": NaN}', "scheduled_for"),
        (
            "/sessions",
            '{"trajectory_id": 1, "scheduled_for": "2030-01-01T10:00:00"}',
            "scheduled_for",
        ),
        (
            "/sessions",
            '{"trajectory_id": 1, "scheduled_for": "9999-12-31T23:59:59-05:00"}',
            "scheduled_for",
        ),
        (
            "/sessions",
            '{"trajectory_id": 1, "scheduled_for": "0001-01-01T00:00:00+01:00"}',
            "scheduled_for",
        ),
    ],
)
def test_non_finite_nul_and_unstorable_datetimes_get_422_naming_the_field(
    client: httpx.Client, path: str, body: str, field: str
) -> None:
    answer = _raw_post(client, path, body, auth=path != "/auth/login")
    assert answer.status_code == 422, answer.text
    assert field in [str(part) for item in answer.json()["detail"] for part in item["loc"]]


def test_validation_errors_never_echo_the_input(client: httpx.Client) -> None:
    secret = "my-secret-password-" + "x" * 300  # too long: refused
    answer = client.post("/auth/login", json={"username": "ther_a", "password": secret})
    assert answer.status_code == 422
    assert "my-secret-password" not in answer.text
    assert all("input" not in item for item in answer.json()["detail"])


def test_an_aware_scheduled_time_is_stored_in_utc(
    service: Service, client: httpx.Client, patient_id: int
) -> None:
    trajectory = _solved_trajectory(service, client, patient_id)
    approval = {"content_hash": trajectory["content_hash"]}
    client.post(f"/trajectories/{trajectory['id']}/approval", json=approval).raise_for_status()
    body = {"trajectory_id": trajectory["id"], "scheduled_for": "2030-01-01T10:00:00+02:00"}
    answer = client.post("/sessions", json=body)
    assert answer.status_code == 201, answer.text
    assert answer.json()["scheduled_for"].startswith("2030-01-01T08:00:00")


def test_params_the_checker_refuses_get_422_at_once_and_queue_nothing(
    service: Service, client: httpx.Client, patient_id: int
) -> None:
    jobs_before = _count(service, Job)
    body = {"patient_id": patient_id, "type": "walk", "params": {"reject": "step_length_m"}}
    answer = client.post("/motions", json=body)
    assert answer.status_code == 422, answer.text
    [error] = answer.json()["detail"]
    assert error["loc"] == ["body", "params", "step_length_m"]
    assert "rejected for walk" in error["msg"]
    assert _count(service, Job) == jobs_before


@pytest.fixture(scope="module")
def solver_checked(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    """A server checking motion params with the default checker, the solver's parser."""
    svc = prepare_service(tmp_path_factory.mktemp("solver-checked"), params_checker=DEFAULT_CHECKER)
    svc.start_server()
    with svc.login("ther_a") as therapist:
        yield therapist
    svc.stop()


@pytest.mark.parametrize(
    "params, field, reason",
    [
        ({"duration_s": -1}, "duration_s", "outside"),
        ({"no_such_param": 1}, "no_such_param", "unknown parameter"),
    ],
)
def test_the_default_checker_is_the_solvers_parser(
    solver_checked: httpx.Client, params: dict, field: str, reason: str
) -> None:
    body = {"code": "VAL-S", "height_m": 1.7, "body_mass_kg": 70}
    patient = solver_checked.post("/patients", json=body)
    patient_id = (
        patient.json()["id"]
        if patient.status_code == 201
        else solver_checked.get("/patients").json()[0]["id"]
    )
    answer = solver_checked.post(
        "/motions", json={"patient_id": patient_id, "type": "stand", "params": params}
    )
    assert answer.status_code == 422, answer.text
    [error] = answer.json()["detail"]
    assert error["loc"] == ["body", "params", field] and reason in error["msg"]
    good = {"patient_id": patient_id, "type": "stand", "params": {"duration_s": 2.0}}
    assert solver_checked.post("/motions", json=good).status_code == 201
