"""Login throttling and admission (under concurrency), input PostgreSQL cannot store."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from service_harness import Service, password_of, prepare_service
from service_queue import submit
from sqlalchemy import func, select

from server.models import LoginFailure

pytestmark = pytest.mark.slow
GUESSES = 40


def _login(service: Service, username: str, password: str) -> int:
    answer = httpx.post(
        f"{service.url}/api/v1/auth/login",
        json={"username": username, "password": password},
        timeout=60,
    )
    return answer.status_code


def test_concurrent_wrong_passwords_verify_at_most_the_limit(queue_server: Service) -> None:
    limit = queue_server.settings.login_max_failures
    with ThreadPoolExecutor(GUESSES) as pool:
        codes = Counter(
            pool.map(lambda i: _login(queue_server, "ther_b", f"guess-{i}"), range(GUESSES))
        )
    assert codes == {401: limit, 429: GUESSES - limit}, codes


@pytest.fixture(scope="module")
def tight(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A server with small allowances: 3 logins per address, 1 verification at a time,
    2 active jobs per user."""
    svc = prepare_service(
        tmp_path_factory.mktemp("tight"),
        login_burst="3",
        login_rate_per_s="0.01",
        password_checks_max="1",
        password_check_wait_s="0.05",
        max_active_jobs_per_user="2",
    )
    svc.start_server()
    yield svc
    svc.stop()


def _from(address: str) -> httpx.Client:
    """A client whose connections come from loopback ``address`` (its own bucket)."""
    return httpx.Client(transport=httpx.HTTPTransport(local_address=address), timeout=60)


def _rows(service: Service, model: type) -> int:
    db = service.database()
    with db.session() as session:
        n = session.scalar(select(func.count()).select_from(model))
    db.dispose()
    return n


def test_an_address_beyond_its_burst_gets_429_before_any_password_check(tight: Service) -> None:
    failures_before = _rows(tight, LoginFailure)
    with _from("127.0.0.2") as client:
        codes = [
            client.post(
                f"{tight.url}/api/v1/auth/login", json={"username": f"nobody-{i}", "password": "x"}
            )
            for i in range(5)
        ]
    assert [c.status_code for c in codes] == [401, 401, 401, 429, 429]
    assert "too many logins from your address" in codes[3].json()["detail"]
    assert int(codes[3].headers["retry-after"]) >= 1
    assert _rows(tight, LoginFailure) == failures_before + 3


def test_concurrent_password_checks_are_capped(tight: Service) -> None:
    def attempt(i: int) -> httpx.Response:
        with _from(f"127.0.0.{10 + i}") as client:
            body = {"username": f"someone-{i}", "password": "wrong"}
            return client.post(f"{tight.url}/api/v1/auth/login", json=body)

    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(attempt, range(8)))
    codes = Counter(a.status_code for a in answers)
    assert codes[401] >= 1 and codes[429] >= 1, codes
    busy = [a for a in answers if a.status_code == 429]
    assert all("too many logins in progress" in a.json()["detail"] for a in busy)


def test_a_user_beyond_the_active_job_cap_gets_429(tight: Service) -> None:
    with _from("127.0.0.30") as raw:
        token = raw.post(
            f"{tight.url}/api/v1/auth/login",
            json={"username": "ther_a", "password": password_of("ther_a")},
        ).json()["access_token"]
    client = httpx.Client(
        base_url=f"{tight.url}/api/v1", headers={"Authorization": f"Bearer {token}"}
    )
    patient = client.post("/patients", json={"code": "Q-1", "height_m": 1.7, "body_mass_kg": 70})
    patient_id = patient.json()["id"]
    first, _ = submit(client, patient_id, {}), submit(client, patient_id, {})
    refused = client.post("/motions", json={"patient_id": patient_id, "type": "walk"})
    assert refused.status_code == 429 and refused.json()["code"] == "too_many_jobs"
    assert "2 jobs queued or running (limit 2)" in refused.json()["detail"]
    client.post(f"/jobs/{first}/cancel").raise_for_status()
    submit(client, patient_id, {})
    client.close()


def test_nul_and_non_finite_input_is_refused_on_both_backends(queue_server: Service) -> None:
    login = httpx.post(
        f"{queue_server.url}/api/v1/auth/login",
        json={"username": "a\u0000b", "password": "x"},
    )
    assert login.status_code == 422, login.text
    with queue_server.login("ther_a") as client:
        patient = client.post(
            "/patients", json={"code": "NUL-1", "height_m": 1.7, "body_mass_kg": 70}
        ).json()
        body = f'{{"patient_id": {patient["id"]}, "type": "sit", "params": {{"x": Infinity}}}}'
        answer = client.post("/motions", content=body, headers={"content-type": "application/json"})
    assert answer.status_code == 422, answer.text
