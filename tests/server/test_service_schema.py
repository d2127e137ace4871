"""schemathesis against the served OpenAPI schema: no 5xx, every response as documented.

Each generated case runs with a freshly minted session of the role the operation needs
(admin for /users and /audit, else a therapist), so a fuzzed logout or deactivation
cannot starve the cases after it. Bounded: a few examples per operation.
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
import schemathesis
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
from service_harness import Service, prepare_service
from sqlalchemy import select, update

from server.db.sessions import Database
from server.models import AuthSession, User
from server.security.tokens import new_token, token_digest

pytestmark = pytest.mark.slow
EXAMPLES = 10
CHECKS = [
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
    content_type_conformance,
]


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A server whose event streams end after 1 s and whose login throttle is generous."""
    svc = prepare_service(tmp_path_factory.mktemp("fuzz"), sse_max_s="1", login_max_failures="1000")
    svc.start_server()
    with svc.login("ther_a") as client:
        patient = client.post(
            "/patients", json={"code": "FUZZ-1", "height_m": 1.7, "body_mass_kg": 70}
        ).json()
        client.post("/motions", json={"patient_id": patient["id"], "type": "sit"})
    yield svc
    svc.stop()


@pytest.fixture(scope="module")
def api_schema(fuzzed: Service) -> schemathesis.BaseSchema:
    return schemathesis.openapi.from_url(f"{fuzzed.url}/openapi.json")


@pytest.fixture(scope="module")
def fuzzed_db(fuzzed: Service) -> Iterator[Database]:
    db = fuzzed.database()
    yield db
    db.dispose()


def _mint_session(db: Database, username: str) -> str:
    """Reactivate ``username`` and give it a new session, without a (slow) Argon2 login."""
    token = new_token()
    with db.transaction() as session:
        session.execute(
            update(User)
            .where(User.username == username)
            .values(active=True, must_change_password=False)
        )
        user_id = session.scalar(select(User.id).where(User.username == username))
        session.add(
            AuthSession(user_id=user_id, token_sha256=token_digest(token), csrf_token="unused")
        )
    return token


def _run_operation(
    operation: schemathesis.APIOperation, mode: GenerationMode, service: Service, db: Database
) -> None:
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
        token = _mint_session(db, username)
        case.call_and_validate(
            base_url=service.url,
            headers={"Authorization": f"Bearer {token}"},
            checks=CHECKS,
            timeout=10,
        )

    run()


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE])
def test_api_conforms_to_its_schema(
    api_schema: schemathesis.BaseSchema, fuzzed: Service, fuzzed_db: Database, mode: GenerationMode
) -> None:
    failures: dict[str, str] = {}
    operations = [result.ok() for result in api_schema.get_all_operations()]
    assert len(operations) >= 28
    for operation in operations:
        try:
            _run_operation(operation, mode, fuzzed, fuzzed_db)
        except Unsatisfiable:
            assert mode == GenerationMode.NEGATIVE, operation.label  # nothing to make invalid
        except (AssertionError, FailureGroup) as failure:
            failures[operation.label] = str(failure)[:2000]
    assert failures == {}, "\n\n".join(f"{k}: {v}" for k, v in failures.items())


def test_the_schema_has_examples_for_request_bodies(fuzzed: Service) -> None:
    components = httpx.get(f"{fuzzed.url}/openapi.json").json()["components"]["schemas"]
    for name in ("PatientCreate", "MotionCreate", "UserCreate", "SessionCreate"):
        assert components[name].get("examples"), name
