"""schemathesis against the served OpenAPI schema: no 5xx, every response as documented.

Each generated case runs with a freshly minted session of the role the operation needs
(admin for /users and /audit, else a therapist), so a fuzzed logout or deactivation
cannot starve the cases after it. Bounded: a few examples per operation.

The database holds a patient with a solved trajectory, its approval and a scheduled
session with logs; positive cases of non-destructive operations address those objects
(the generated ids would almost always be unknown, testing only the 404 path), and the
minted session restores what a fuzzed case may have changed (roles, the assignment).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import pytest
import schemathesis
import service_runner
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.core.failures import FailureGroup
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)
from service_harness import USERS, Service, prepare_service
from sqlalchemy import select, update

from server.db.sessions import Database
from server.models import AuthSession, Patient, TherapySession, User
from server.queue.worker import Worker
from server.security.tokens import new_token, token_digest
from server.session_logs import append_batch

pytestmark = pytest.mark.slow
EXAMPLES = 10
CHECKS = [
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
    content_type_conformance,
]


@dataclass(frozen=True)
class Seeded:
    """Ids of the objects the positive cases address, by path parameter name; DELETE
    cases address ``doomed_patient_id`` instead (small generated ids would hit the seeds)."""

    ids: dict[str, int]
    doomed_patient_id: int


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A server whose event streams end after 1 s and whose login throttle is generous, with
    the hardware supervisor (the simulated robot) behind its routes."""
    svc = prepare_service(tmp_path_factory.mktemp("fuzz"), sse_max_s="1", login_max_failures="1000")
    svc.start_server()
    svc.start_supervisor()
    yield svc
    svc.stop()


@pytest.fixture(scope="module")
def seeded(fuzzed: Service) -> Seeded:
    """Patient -> solved job -> trajectory -> approval -> session with a log batch."""
    db = fuzzed.database()
    with fuzzed.login("ther_a") as client:
        patient = client.post(
            "/patients", json={"code": "FUZZ-1", "height_m": 1.7, "body_mass_kg": 70}
        ).json()
        motion = client.post(
            "/motions", json={"patient_id": patient["id"], "type": "sit", "params": {"steps": 1}}
        ).json()
        Worker(db, fuzzed.settings, runner=service_runner.run_motion).run_one()
        job = client.get(f"/jobs/{motion['job_id']}").json()
        trajectory = client.get(f"/trajectories/{job['trajectory_id']}").json()
        client.post(
            f"/trajectories/{trajectory['id']}/approval",
            json={"content_hash": trajectory["content_hash"]},
        ).raise_for_status()
        therapy = client.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()
        client.post("/motions", json={"patient_id": patient["id"], "type": "stand"})
        doomed = client.post(
            "/patients", json={"code": "FUZZ-2", "height_m": 1.6, "body_mass_kg": 60}
        ).json()
        with db.transaction() as session:
            append_batch(
                session,
                therapy["id"],
                t_start_s=0.0,
                period_s=0.01,
                channels=["hip_right"],
                reference=[[0.1 * i] for i in range(10)],
                measured=[[0.1 * i + 0.01] for i in range(10)],
            )
            ther_b = session.scalar(select(User.id).where(User.username == "ther_b"))
    db.dispose()
    return Seeded(
        {
            "patient_id": patient["id"],
            "motion_id": motion["id"],
            "job_id": job["id"],
            "trajectory_id": trajectory["id"],
            "session_id": therapy["id"],
            "user_id": ther_b,
        },
        doomed_patient_id=doomed["id"],
    )


@pytest.fixture(scope="module")
def api_schema(fuzzed: Service) -> schemathesis.BaseSchema:
    return schemathesis.openapi.from_url(f"{fuzzed.url}/openapi.json")


@pytest.fixture(scope="module")
def fuzzed_db(fuzzed: Service) -> Iterator[Database]:
    db = fuzzed.database()
    yield db
    db.dispose()


def _mint_session(db: Database, username: str, seeded: Seeded) -> str:
    """Restore the test users (active, role, ``ther_a`` assigned to the seeded patient) and
    give ``username`` a new session, without a (slow) Argon2 login."""
    token = new_token()
    with db.transaction() as session:
        for name, role in USERS.items():
            session.execute(
                update(User)
                .where(User.username == name)
                .values(active=True, must_change_password=False, role=role)
            )
        user_id = session.scalar(select(User.id).where(User.username == username))
        ther_a = session.scalar(select(User.id).where(User.username == "ther_a"))
        patient = session.get(Patient, seeded.ids["patient_id"])
        if patient is not None and ther_a not in {t.id for t in patient.therapists}:
            patient.therapists.append(session.get(User, ther_a))
        session.add(
            AuthSession(user_id=user_id, token_sha256=token_digest(token), csrf_token="unused")
        )
    return token


def _address_seeded(case: schemathesis.Case, seeded: Seeded) -> None:
    """Point a positive case's path ids at the seeded objects (DELETE: at the doomed one)."""
    for name in case.path_parameters or {}:
        if case.method.upper() == "DELETE":
            case.path_parameters[name] = seeded.doomed_patient_id
        elif name in seeded.ids:
            case.path_parameters[name] = seeded.ids[name]


def _run_operation(
    operation: schemathesis.APIOperation,
    mode: GenerationMode,
    service: Service,
    db: Database,
    seeded: Seeded,
) -> set[int]:
    """Run the operation's generated cases; return the status codes they got."""
    statuses: set[int] = set()
    admin_paths = ("/api/v1/users", "/api/v1/audit")
    username = "admin" if operation.path.startswith(admin_paths) else "ther_a"

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    def run(case: schemathesis.Case) -> None:
        token = _mint_session(db, username, seeded)
        if mode == GenerationMode.POSITIVE:
            _address_seeded(case, seeded)
        response = case.call_and_validate(
            base_url=service.url,
            headers={"Authorization": f"Bearer {token}"},
            checks=CHECKS,
            timeout=10,
        )
        statuses.add(response.status_code)

    run()
    return statuses


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE])
def test_api_conforms_to_its_schema(
    api_schema: schemathesis.BaseSchema,
    fuzzed: Service,
    fuzzed_db: Database,
    seeded: Seeded,
    mode: GenerationMode,
) -> None:
    failures: dict[str, str] = {}
    statuses: dict[str, set[int]] = {}
    operations = [result.ok() for result in api_schema.get_all_operations()]
    assert len(operations) >= 28
    for operation in operations:
        try:
            statuses[operation.label] = _run_operation(operation, mode, fuzzed, fuzzed_db, seeded)
        except Unsatisfiable:
            assert mode == GenerationMode.NEGATIVE, operation.label  # nothing to make invalid
        except (AssertionError, FailureGroup) as failure:
            failures[operation.label] = str(failure)[:2000]
    assert failures == {}, "\n\n".join(f"{k}: {v}" for k, v in failures.items())
    if mode == GenerationMode.POSITIVE:
        with fuzzed_db.session() as session:  # the seeded objects were reached, not deleted
            assert session.get(TherapySession, seeded.ids["session_id"]) is not None
        for label in (
            "GET /api/v1/trajectories/{trajectory_id}",
            "GET /api/v1/trajectories/{trajectory_id}/series",
            "GET /api/v1/sessions/{session_id}",
            "GET /api/v1/sessions/{session_id}/logs",
            "GET /api/v1/patients/{patient_id}",
            "GET /api/v1/jobs/{job_id}",
        ):
            assert 200 in statuses.get(label, set()), (label, statuses.get(label))


def test_the_schema_has_examples_for_request_bodies(fuzzed: Service) -> None:
    components = httpx.get(f"{fuzzed.url}/openapi.json").json()["components"]["schemas"]
    for name in ("PatientCreate", "MotionCreate", "UserCreate", "SessionCreate"):
        assert components[name].get("examples"), name
