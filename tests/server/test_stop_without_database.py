"""A stop's login without the database (server.api.stop_logins): a login this API process
confirmed passes a stop while the PostgreSQL database refuses every connection; one it never
confirmed does not, nor does any other request; a logout reaches the stop path once the
stop's freshness window has passed. Real HTTP against the API on a real PostgreSQL; no
supervisor runs, so a stop that passed its login is answered ``supervisor_unavailable`` (the
console's browser test, test_console_database_loss.py, sends one to a real supervisor)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from datetime import UTC, datetime

import pytest
from service_harness import (
    Service,
    allow_connections,
    postgres_database,
    prepare_service,
    require_postgres,
)

from server.api.login import Caller, Login
from server.api.stop_logins import STOP_FRESH_S, RecentLogins
from server.models import Role

pytestmark = pytest.mark.postgres


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Service, str]]:
    require_postgres()
    with postgres_database() as url:
        svc = prepare_service(tmp_path_factory.mktemp("stop-without-db"), database_url=url)
        svc.start_server()
        try:
            yield svc, url
        finally:
            allow_connections(url, allowed=True)
            svc.stop()


def _code(answer) -> str | None:
    return answer.json().get("code")


def test_a_confirmed_login_stops_without_the_database_and_an_unconfirmed_one_does_not(
    service: tuple[Service, str],
) -> None:
    svc, url = service
    with svc.login("ther_a") as therapist, svc.login("engineer") as engineer:
        assert therapist.get("/auth/me").status_code == 200  # confirmed by the database
        # the engineer's token came from /auth/login: never confirmed by a request
        allow_connections(url, allowed=False)
        # past the fresh window: the stop reads the database first, which cannot answer
        time.sleep(STOP_FRESH_S + 0.2)
        try:
            for path in ("/sessions/1/stop", "/sessions/1/estop"):
                stopped = therapist.post(path, json={})
                # past the login: only the robot's supervisor is missing here
                assert stopped.status_code == 503 and _code(stopped) == "supervisor_unavailable"
            refused = engineer.post("/sessions/1/stop", json={})
            assert refused.status_code == 503 and _code(refused) == "database_unavailable"
            # nothing but a stop takes a login from memory
            read = therapist.get("/auth/me")
            assert read.status_code == 503 and _code(read) == "database_unavailable"
        finally:
            allow_connections(url, allowed=True)
    # the first stop found the database away (logged); the second went to memory first
    log = (svc.data_dir / "server.log").read_text()
    assert log.count("without the database, which cannot answer") == 1, log


def test_a_logout_is_forgotten_by_the_stop_path_even_without_the_database(
    service: tuple[Service, str],
) -> None:
    svc, url = service
    with svc.login("ther_a") as therapist, svc.login("ther_a") as other:
        assert therapist.get("/auth/me").status_code == 200
        assert other.get("/auth/me").status_code == 200
        assert therapist.post("/auth/logout").status_code == 204
        allow_connections(url, allowed=False)
        try:
            # within the fresh window, but forgotten: the stop must ask the database
            ended = therapist.post("/sessions/1/stop", json={})
            assert ended.status_code == 503 and _code(ended) == "database_unavailable"
            # the same user's other login is still live
            stopped = other.post("/sessions/1/stop", json={})
            assert stopped.status_code == 503 and _code(stopped) == "supervisor_unavailable"
        finally:
            allow_connections(url, allowed=True)
        # with the database back, the logout is the database's to say
        assert therapist.post("/sessions/1/stop", json={}).status_code == 401


def _login(login_id: int, user_id: int | None = None) -> Login:
    now = datetime.now(UTC)
    user_id = login_id if user_id is None else user_id
    user = Caller(user_id, f"user{user_id}", Role.THERAPIST, True, False, now)
    return Login(login_id, "csrf", now, None, user)


def test_the_recent_logins_age_bound_and_forgetting() -> None:
    clock = [100.0]
    recent = RecentLogins(capacity=2, clock=lambda: clock[0])
    recent.remember("a", _login(1))
    clock[0] += STOP_FRESH_S
    found = recent.confirmed_within("a", STOP_FRESH_S)
    assert found is not None and found[0].id == 1 and found[1] == pytest.approx(STOP_FRESH_S)
    clock[0] += 0.01
    assert recent.confirmed_within("a", STOP_FRESH_S) is None  # too old for the fresh path
    assert recent.confirmed_within("a", 900.0) is not None  # not for the fallback
    recent.remember("b", _login(2))
    recent.remember("a", _login(1))  # confirmed again: the newest
    recent.remember("c", _login(3))  # the least recently confirmed ("b") goes
    assert recent.confirmed_within("b", 900.0) is None
    assert recent.confirmed_within("a", 900.0) is not None
    assert recent.confirmed_within("c", 900.0) is not None
    recent.forget(3, login_id=99)  # another login of the user: nothing
    assert recent.confirmed_within("c", 900.0) is not None
    recent.remember("d", _login(1, user_id=3))  # a second login of user 3 ("a" drops out)
    recent.forget(3, keep=1)  # a password change on login 1: the others go
    assert recent.confirmed_within("c", 900.0) is None
    assert recent.confirmed_within("d", 900.0) is not None
