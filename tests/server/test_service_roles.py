"""Authorisation: every endpoint x every role x another therapist's patient (OWASP API1/5).

Roles are anonymous, admin, engineer, the owning therapist of the objects (``ther_a``) and
another therapist (``ther_b``). Each expectation is the exact status code; refusals are 401
(no login), 403 (wrong role) and 404 (an object of a patient not assigned to the caller).
Allowed calls are given bodies that keep the fixture's objects as they are (e.g. a body
that fails validation after the role check), so the cases do not depend on their order.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import httpx
import pytest
import service_runner
from service_harness import Service, password_of, prepare_service
from sqlalchemy import update

from server.models import SessionState, TherapySession
from server.queue.worker import Worker

ROLES = ("anonymous", "admin", "engineer", "ther_b", "ther_a")


@dataclass(frozen=True)
class World:
    """Ids of the objects of ``ther_a``'s patient and a few targets."""

    patient: int
    patient_to_delete: int
    motion: int
    job: int
    trajectory: int
    session: int
    aborted_session: int
    ther_a: int
    ther_b: int
    victim: int


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """The API server with the hardware supervisor (the simulated robot), so that its routes
    answer by role rather than 503; event streams end after 1 s."""
    svc = prepare_service(tmp_path_factory.mktemp("roles"), sse_max_s="1")
    svc.start_server()
    svc.start_supervisor()
    yield svc
    svc.stop()


@pytest.fixture(scope="module")
def world(service: Service) -> World:
    """ther_a's patient with a solved, approved trajectory and a session; ther_b's own."""
    with service.login("admin") as admin:
        users = {u["username"]: u["id"] for u in admin.get("/users").json()}
        victim = admin.post(
            "/users",
            json={"username": "victim", "password": password_of("victim"), "role": "engineer"},
        ).json()["id"]
    with service.login("ther_a") as a, service.login("ther_b") as b:
        body = {"height_m": 1.7, "body_mass_kg": 70.0}
        patient = a.post("/patients", json={"code": "ROLE-A", **body}).json()["id"]
        doomed = a.post("/patients", json={"code": "ROLE-DEL", **body}).json()["id"]
        b.post("/patients", json={"code": "ROLE-B", **body}).raise_for_status()
        motion = a.post(
            "/motions", json={"patient_id": patient, "type": "sit", "params": {"steps": 1}}
        ).json()
        db = service.database()
        Worker(db, service.settings, runner=service_runner.run_motion).run_one()
        job = a.get(f"/jobs/{motion['job_id']}").json()
        trajectory = a.get(f"/trajectories/{job['trajectory_id']}").json()
        a.post(
            f"/trajectories/{trajectory['id']}/approval",
            json={"content_hash": trajectory["content_hash"]},
        ).raise_for_status()
        session = a.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()["id"]
        aborted = a.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()["id"]
    with db.transaction() as tx:  # the supervisor routes of ther_a are refused for it: 409
        tx.execute(
            update(TherapySession)
            .where(TherapySession.id == aborted)
            .values(state=SessionState.ABORTED, end_reason="aborted for the role matrix")
        )
    db.dispose()
    return World(
        patient,
        doomed,
        motion["id"],
        job["id"],
        trajectory["id"],
        session,
        aborted,
        users["ther_a"],
        users["ther_b"],
        victim,
    )


@dataclass(frozen=True)
class Case:
    """One endpoint: method, path template, body, and the status expected per role."""

    method: str
    path: str
    expect: dict[str, int]
    body: Any = None
    fresh_login: bool = False  # the call revokes the caller's session

    def url(self, w: World) -> str:
        return self.path.format(
            patient_id=w.patient,
            motion_id=w.motion,
            job_id=w.job,
            trajectory_id=w.trajectory,
            session_id=w.session,
            aborted_id=w.aborted_session,
            user_id=w.ther_b,
            victim_id=w.victim,
            doomed_id=w.patient_to_delete,
        )


def roles(
    anonymous: int = 401,
    admin: int = 403,
    engineer: int = 403,
    ther_b: int = 403,
    ther_a: int = 403,
) -> dict[str, int]:
    return {
        "anonymous": anonymous,
        "admin": admin,
        "engineer": engineer,
        "ther_b": ther_b,
        "ther_a": ther_a,
    }


EVERYONE_200 = roles(200, 200, 200, 200, 200)
OWNER_ONLY = roles(ther_b=404, ther_a=200)
OWNER_OR_ENGINEER = roles(engineer=200, ther_b=404, ther_a=200)
THERAPISTS = roles(ther_b=200, ther_a=200)
ADMIN = roles(admin=200)

CASES = [
    Case("GET", "/health", EVERYONE_200),
    Case(
        "POST",
        "/auth/login",
        roles(200, 200, 200, 200, 200),
        body={"username": "ther_b", "password": password_of("ther_b")},
    ),
    Case("POST", "/auth/logout", roles(401, 204, 204, 204, 204), fresh_login=True),
    Case("GET", "/auth/me", roles(401, 200, 200, 200, 200)),
    Case(
        "POST",
        "/auth/password",
        roles(401, 422, 422, 422, 422),
        body={"current_password": "x", "new_password": "short"},
    ),
    Case("GET", "/users", ADMIN),
    Case(
        "POST", "/users", roles(admin=422), body={"username": "!", "password": "x", "role": "admin"}
    ),
    Case("PATCH", "/users/{user_id}", ADMIN, body={"active": True}),
    Case("POST", "/users/{victim_id}/revoke-sessions", roles(admin=204)),
    Case("GET", "/patients", THERAPISTS),
    Case("POST", "/patients", roles(ther_b=422, ther_a=422), body={"code": "?"}),
    Case("GET", "/patients/{patient_id}", OWNER_ONLY),
    Case("PUT", "/patients/{patient_id}/therapists", ADMIN, body={"user_ids": ["{ther_a}"]}),
    Case("GET", "/patients/{patient_id}/export", OWNER_ONLY),
    Case("DELETE", "/patients/{doomed_id}", roles(ther_b=404, ther_a=204)),
    Case("GET", "/motions", THERAPISTS),
    Case(
        "POST",
        "/motions",
        roles(ther_b=404, ther_a=201),
        body={"patient_id": "{patient}", "type": "walk", "params": {"steps": 1}},
    ),
    Case("GET", "/motions/{motion_id}", OWNER_ONLY),
    Case("POST", "/motions/{motion_id}/cancel", roles(ther_b=404, ther_a=409)),
    Case("GET", "/jobs", roles(engineer=200, ther_b=200, ther_a=200)),
    Case("GET", "/jobs/{job_id}", OWNER_OR_ENGINEER),
    Case("GET", "/jobs/{job_id}/events", OWNER_OR_ENGINEER),
    Case("POST", "/jobs/{job_id}/cancel", roles(engineer=409, ther_b=404, ther_a=409)),
    Case("GET", "/trajectories/{trajectory_id}", OWNER_OR_ENGINEER),
    Case("GET", "/trajectories/{trajectory_id}/series", OWNER_OR_ENGINEER),
    Case("GET", "/trajectories/{trajectory_id}/file", OWNER_OR_ENGINEER),
    Case(
        "POST",
        "/trajectories/{trajectory_id}/approval",
        roles(ther_b=404, ther_a=409),
        body={"content_hash": "0" * 64},
    ),
    Case("GET", "/sessions", THERAPISTS),
    Case(
        "POST", "/sessions", roles(ther_b=404, ther_a=201), body={"trajectory_id": "{trajectory}"}
    ),
    Case("GET", "/sessions/{session_id}", OWNER_ONLY),
    Case("GET", "/sessions/{session_id}/logs", OWNER_ONLY),
    # The hardware supervisor (the simulated robot, inactive): arm, start and heartbeat are
    # asked of an aborted session, which the supervisor refuses (409), so the robot never
    # moves here; stop and emergency stop are never refused to a logged-in user.
    Case("GET", "/supervisor", roles(401, 200, 200, 200, 200)),
    Case("POST", "/supervisor/acknowledge", roles(engineer=200, ther_b=200, ther_a=200)),
    Case("POST", "/supervisor/release", roles(ther_b=409, ther_a=409)),
    Case("GET", "/supervisor/pose", roles(engineer=200, ther_b=200, ther_a=200)),
    Case("POST", "/sessions/{aborted_id}/preflight", roles(ther_b=404, ther_a=409)),
    Case("POST", "/sessions/{aborted_id}/arm", roles(ther_b=404, ther_a=409)),
    Case("POST", "/sessions/{aborted_id}/start", roles(ther_b=404, ther_a=409)),
    Case("POST", "/sessions/{aborted_id}/heartbeat", roles(ther_b=404, ther_a=409)),
    Case("POST", "/sessions/{session_id}/stop", roles(401, 200, 200, 200, 200)),
    Case("POST", "/sessions/{session_id}/estop", roles(401, 200, 200, 200, 200)),
    Case("GET", "/sessions/{session_id}/telemetry", OWNER_ONLY),
    Case("GET", "/sessions/{session_id}/can-log", roles(ther_b=404, ther_a=404)),
    Case("GET", "/audit", ADMIN),
    Case("GET", "/audit/verify", ADMIN),
]


def _fill(body: Any, w: World) -> Any:
    values = {"{ther_a}": w.ther_a, "{patient}": w.patient, "{trajectory}": w.trajectory}
    if isinstance(body, dict):
        return {k: _fill(v, w) for k, v in body.items()}
    if isinstance(body, list):
        return [_fill(v, w) for v in body]
    return values.get(body, body) if isinstance(body, str) else body


@pytest.fixture(scope="module")
def clients(service: Service) -> Iterator[dict[str, httpx.Client]]:
    """One logged-in client per role, plus an anonymous one."""
    made = {name: service.login(name) for name in ROLES if name != "anonymous"}
    made["anonymous"] = httpx.Client(base_url=f"{service.url}/api/v1", timeout=10)
    yield made
    for client in made.values():
        client.close()


def test_the_matrix_covers_every_operation(service: Service) -> None:
    schema = httpx.get(f"{service.url}/openapi.json").json()
    operations = {
        (method.upper(), path.removeprefix("/api/v1"))
        for path, item in schema["paths"].items()
        for method in item
    }
    covered = {
        (
            c.method,
            c.path.replace("{victim_id}", "{user_id}")
            .replace("{doomed_id}", "{patient_id}")
            .replace("{aborted_id}", "{session_id}"),
        )
        for c in CASES
    }
    assert operations == covered


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.method} {c.path}")
def test_role_matrix(
    case: Case, world: World, clients: dict[str, httpx.Client], service: Service
) -> None:
    got = {}
    for role in ROLES:
        client = clients[role]
        if case.fresh_login and role != "anonymous":
            client = service.login(role)
        answer = client.request(case.method, case.url(world), json=_fill(case.body, world))
        client.cookies.clear()  # the login case sets the console's cookie; bearer only here
        got[role] = answer.status_code
        if answer.status_code in (401, 403, 404):
            assert answer.json()["code"] in ("not_authenticated", "forbidden", "not_found")
    assert got == case.expect


def test_lists_never_show_another_therapists_objects(
    world: World, clients: dict[str, httpx.Client]
) -> None:
    other = clients["ther_b"]
    assert world.patient not in [p["id"] for p in other.get("/patients").json()]
    assert other.get("/motions", params={"patient_id": world.patient}).json() == []
    assert world.job not in [j["id"] for j in other.get("/jobs").json()]
    assert other.get("/sessions", params={"patient_id": world.patient}).json() == []
    owner = clients["ther_a"]
    assert world.patient in [p["id"] for p in owner.get("/patients").json()]
    assert world.job in [j["id"] for j in owner.get("/jobs").json()]
