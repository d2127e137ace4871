"""Login, Argon2id, throttling, inactivity expiry, revocation, cookies with CSRF."""

from __future__ import annotations

from datetime import timedelta
from pathlib import Path

import httpx
import pytest
from service_harness import Service, password_of, prepare_service
from sqlalchemy import select, update

from server.accounts import create_user
from server.db.types import utc_now
from server.models import AuthSession, Role, User
from server.security.tokens import token_digest


def _login(service: Service, username: str, password: str) -> httpx.Response:
    return httpx.post(
        f"{service.url}/api/v1/auth/login", json={"username": username, "password": password}
    )


def _me(service: Service, token: str) -> httpx.Response:
    return httpx.get(f"{service.url}/api/v1/auth/me", headers={"Authorization": f"Bearer {token}"})


def test_login_answers_a_bearer_token_and_passwords_are_argon2id(service: Service) -> None:
    answer = _login(service, "ther_a", password_of("ther_a"))
    assert answer.status_code == 200
    body = answer.json()
    assert body["token_type"] == "bearer" and body["user"]["role"] == "therapist"
    assert _me(service, body["access_token"]).json()["username"] == "ther_a"
    db = service.database()
    with db.session() as session:
        hashes = session.scalars(select(User.password_hash)).all()
        tokens = session.scalars(select(AuthSession.token_sha256)).all()
    db.dispose()
    assert all(h.startswith("$argon2id$") for h in hashes)
    assert body["access_token"] not in tokens and token_digest(body["access_token"]) in tokens


def test_failed_logins_are_throttled_per_user_name(service: Service) -> None:
    db = service.database()
    with db.transaction("durable") as session:
        create_user(session, "target", password_of("target"), Role.THERAPIST, actor=None)
    db.dispose()
    codes = [_login(service, "target", "wrong").status_code for _ in range(5)]
    assert codes == [401] * 5
    blocked = _login(service, "target", password_of("target"))
    assert blocked.status_code == 429 and int(blocked.headers["retry-after"]) > 0
    assert blocked.json()["code"] == "too_many_attempts"
    assert _login(service, "ther_b", password_of("ther_b")).status_code == 200


def test_unknown_user_and_wrong_password_answer_alike(service: Service) -> None:
    unknown = _login(service, "nobody", "whatever-password")
    wrong = _login(service, "ther_a", "whatever-password")
    assert unknown.status_code == wrong.status_code == 401
    assert unknown.json() == wrong.json()


def test_sessions_expire_after_inactivity(service: Service) -> None:
    token = _login(service, "engineer", password_of("engineer")).json()["access_token"]
    assert _me(service, token).status_code == 200
    idle = timedelta(seconds=service.settings.session_inactivity_timeout_s + 1)
    db = service.database()
    with db.transaction() as session:
        session.execute(
            update(AuthSession)
            .where(AuthSession.token_sha256 == token_digest(token))
            .values(last_seen_at=utc_now() - idle)
        )
    db.dispose()
    answer = _me(service, token)
    assert answer.status_code == 401 and "inactivity" in answer.json()["detail"]


def test_logout_and_admin_revocation_end_sessions(service: Service) -> None:
    token = _login(service, "ther_b", password_of("ther_b")).json()["access_token"]
    other = _login(service, "ther_b", password_of("ther_b")).json()["access_token"]
    headers = {"Authorization": f"Bearer {token}"}
    assert httpx.post(f"{service.url}/api/v1/auth/logout", headers=headers).status_code == 204
    assert _me(service, token).status_code == 401
    assert _me(service, other).status_code == 200
    with service.login("admin") as admin:
        ther_b = next(u for u in admin.get("/users").json() if u["username"] == "ther_b")
        assert admin.post(f"/users/{ther_b['id']}/revoke-sessions").status_code == 204
    assert _me(service, other).status_code == 401


def test_deactivated_users_lose_their_sessions_and_cannot_log_in(service: Service) -> None:
    db = service.database()
    with db.transaction("durable") as session:
        user_id = create_user(
            session, "leaver", password_of("leaver"), Role.ENGINEER, actor=None
        ).id
    db.dispose()
    token = _login(service, "leaver", password_of("leaver")).json()["access_token"]
    with service.login("admin") as admin:
        assert admin.patch(f"/users/{user_id}", json={"active": False}).json()["active"] is False
    assert _me(service, token).status_code == 401
    assert _login(service, "leaver", password_of("leaver")).status_code == 401


def test_cookie_sessions_need_the_csrf_header_on_writes(service: Service) -> None:
    with httpx.Client(base_url=f"{service.url}/api/v1") as browser:
        assert (
            browser.post(
                "/auth/login", json={"username": "ther_a", "password": password_of("ther_a")}
            ).status_code
            == 200
        )
        assert browser.get("/patients").status_code == 200
        body = {"code": "CSRF-1", "height_m": 1.7, "body_mass_kg": 60.0}
        refused = browser.post("/patients", json=body)
        assert refused.status_code == 403 and "X-CSRF-Token" in refused.json()["detail"]
        csrf = browser.cookies["exo_csrf"]
        accepted = browser.post("/patients", json=body, headers={"X-CSRF-Token": csrf})
        assert accepted.status_code == 201


def test_a_one_time_password_must_be_changed_first(service: Service) -> None:
    db = service.database()
    with db.transaction("durable") as session:
        create_user(
            session, "fresh", "one-time-secret-1", Role.ADMIN, actor=None, must_change_password=True
        )
    db.dispose()
    login = _login(service, "fresh", "one-time-secret-1").json()
    assert login["password_change_required"] is True
    headers = {"Authorization": f"Bearer {login['access_token']}"}
    api = f"{service.url}/api/v1"
    blocked = httpx.get(f"{api}/users", headers=headers)
    assert blocked.status_code == 403 and "one-time password" in blocked.json()["detail"]
    changed = httpx.post(
        f"{api}/auth/password",
        headers=headers,
        json={"current_password": "one-time-secret-1", "new_password": "my-own-long-secret"},
    )
    assert changed.status_code == 204
    assert httpx.get(f"{api}/users", headers=headers).status_code == 200
    assert _login(service, "fresh", "one-time-secret-1").status_code == 401
    assert (
        _login(service, "fresh", "my-own-long-secret").json()["password_change_required"] is False
    )


@pytest.mark.parametrize("header", ["Bearer not-a-token", "Basic abc"])
def test_bad_credentials_are_401(service: Service, header: str) -> None:
    answer = httpx.get(f"{service.url}/api/v1/patients", headers={"Authorization": header})
    assert answer.status_code == 401


def test_the_last_active_admin_cannot_be_deactivated_or_demoted(service: Service) -> None:
    with service.login("admin") as admin:
        admins = [u for u in admin.get("/users").json() if u["role"] == "admin" and u["active"]]
        for extra in admins[1:]:  # other tests may have made admins; leave exactly one
            admin.patch(f"/users/{extra['id']}", json={"active": False}).raise_for_status()
        me = admin.get("/auth/me").json()
        for change in ({"active": False}, {"role": "engineer"}):
            refused = admin.patch(f"/users/{me['id']}", json=change)
            assert refused.status_code == 409 and "last active admin" in refused.json()["detail"]
        assert admin.patch(f"/users/{me['id']}", json={"role": "admin"}).status_code == 200


def _set_cookies(answer: httpx.Response) -> dict[str, str]:
    """Set-Cookie headers of ``answer`` by cookie name."""
    return {h.split("=", 1)[0]: h for h in answer.headers.get_list("set-cookie")}


def test_cookie_sessions_are_renewed_on_use_and_refuse_a_wrong_csrf(service: Service) -> None:
    with httpx.Client(base_url=f"{service.url}/api/v1") as browser:
        credentials = {"username": "ther_b", "password": password_of("ther_b")}
        login = browser.post("/auth/login", json=credentials)
        timeout = int(service.settings.session_inactivity_timeout_s)
        for answer in (login, browser.get("/auth/me")):
            cookies = _set_cookies(answer)
            assert f"Max-Age={timeout}" in cookies["exo_session"], cookies
            assert f"Max-Age={timeout}" in cookies["exo_csrf"]
            assert "secure" not in cookies["exo_session"].lower()  # loopback, plain HTTP
        body = {"code": "CSRF-2", "height_m": 1.7, "body_mass_kg": 60.0}
        wrong = browser.post("/patients", json=body, headers={"X-CSRF-Token": "0" * 32})
        assert wrong.status_code == 403


def test_cookies_are_secure_when_the_setting_says_so(tmp_path: Path) -> None:
    svc = prepare_service(tmp_path, cookie_secure="true")
    svc.start_server()
    try:
        credentials = {"username": "ther_a", "password": password_of("ther_a")}
        login = httpx.post(f"{svc.url}/api/v1/auth/login", json=credentials)
        cookies = _set_cookies(login)
        assert all("secure" in cookies[name].lower() for name in ("exo_session", "exo_csrf"))
    finally:
        svc.stop()
