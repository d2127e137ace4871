"""Login throttling under concurrency, on SQLite and on PostgreSQL."""

from __future__ import annotations

from collections import Counter
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from service_harness import Service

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
