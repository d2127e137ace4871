"""Fixtures of the console tests: a running ``exo up``, Debian's chromium, screenshots.

The browser is Debian's ``/usr/bin/chromium`` driven by Playwright (``playwright install``
downloads from outside and is never used); ``bash test.sh`` installs it when missing. The
tests fail, not skip, without it.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from console_service import (
    ROOT,
    RunningService,
    password_of,
    prepared_env,
    start_exo_up,
)
from playwright.sync_api import Browser, BrowserContext, Page, expect

CHROMIUM = os.environ.get("EXO_CHROMIUM", "/usr/bin/chromium")
# A login or a page's first requests took over 5 s (Playwright's default) on a 2-core machine
# at load average 12; no test here measures time with these waits.
expect.set_options(timeout=20_000)
SCREENSHOTS = ROOT / "build" / "screenshots"
VIEWPORT = {"width": 1280, "height": 800}  # a tablet in landscape


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args: dict) -> dict:
    """pytest-playwright launches Debian's chromium, never a downloaded build."""
    if not Path(CHROMIUM).exists():
        pytest.fail(
            f"{CHROMIUM} is missing: install Debian's chromium (apt-get install -y chromium); "
            "bash test.sh does it when run as root"
        )
    return {**browser_type_launch_args, "executable_path": CHROMIUM}


@pytest.fixture(scope="session")
def screenshots() -> Path:
    """Folder the tests write each page's screenshot to (git-ignored)."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    return SCREENSHOTS


@dataclass
class World:
    """The shared service and ther_a's solved sit trajectory in it."""

    service: RunningService
    patient_id: int
    patient_code: str
    trajectory_id: int
    content_hash: str
    other_trajectory_id: int  # a second trajectory of ther_a (per-client scenes)
    ther_b_patient_id: int


@pytest.fixture(scope="session")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[World]:
    """One ``exo up`` shared by the console tests, with the test accounts and two real sit
    solves (fddp) of ther_a's patient."""
    data_dir = tmp_path_factory.mktemp("console-shared")
    service = start_exo_up(data_dir, prepared_env(data_dir))
    try:
        with service.api("ther_a") as a, service.api("ther_b") as b:
            body = {"height_m": 1.74, "body_mass_kg": 71.5}
            patient = a.post("/patients", json={"code": "P-SHARED", **body}).json()
            other = b.post("/patients", json={"code": "P-OTHER", **body}).json()
            jobs = [
                a.post(
                    "/motions",
                    json={"patient_id": patient["id"], "type": "sit", "params": params},
                ).json()["job_id"]
                for params in ({"backend": "fddp"}, {"backend": "fddp", "duration_s": 2.0})
            ]
            trajectories = [_wait_trajectory(a, job) for job in jobs]
        yield World(
            service,
            patient["id"],
            patient["code"],
            trajectories[0]["id"],
            trajectories[0]["content_hash"],
            trajectories[1]["id"],
            other["id"],
        )
    finally:
        service.stop()


def _wait_trajectory(client, job_id: int, timeout_s: float = 180) -> dict:
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(f"/jobs/{job_id}").json()
        if job["state"] == "succeeded":
            return client.get(f"/trajectories/{job['trajectory_id']}").json()
        assert job["state"] in ("queued", "running"), job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not finish in {timeout_s} s")


@pytest.fixture
def tablet(browser: Browser) -> Iterator[BrowserContext]:
    """A fresh browser context (no cookies) of tablet size."""
    context = browser.new_context(viewport=VIEWPORT)
    yield context
    context.close()


def log_in(page: Page, base: str, username: str, password: str | None = None) -> None:
    """Log in through the console's form and wait for the start page."""
    page.goto(f"{base}/console/")
    page.fill("#f-username", username)
    page.fill("#f-password", password or password_of(username))
    page.click("form button[type=submit]")
    page.wait_for_selector("#account #logout")
