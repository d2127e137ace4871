"""The console when the service's PostgreSQL database stops answering mid-motion, in a real
browser against the API, a worker (real fddp solve) and the supervisor on the simulated robot.

While a sit plays, the database refuses every connection (``ALLOW_CONNECTIONS false`` and
its backends terminated). STOP, pressed then, is confirmed and stops the robot at once: the
API had confirmed the login before the database went away, and a stop needs nothing else of
it (before stop 25 it was answered 503, and the robot stopped only once the console's
heartbeat, refused alike, timed out: tests/supervisor/test_supervisor_flow.py keeps that
path). The supervisor's own status shows the operator's stop and a held robot, and the page,
whose telemetry comes from the supervisor, shows it too, and says that the session's record
beside it is its last read. A job page says its progress cannot be read, in
the words of a read that changed nothing, and reads it again once the database is back;
STOP is confirmed again, and what the supervisor recorded meanwhile (the session's end, at
the time the robot stopped, its reason, the whole sample log) is in the database, and on the
session page, which read its record again by itself. Screenshots go to build/screenshots/.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from itertools import pairwise
from pathlib import Path

import httpx
import pytest
from console_service import robot_service as running_robot_service
from console_world import log_in
from playwright.sync_api import Browser, Page, expect
from service_flow import run_flow
from service_harness import Service, allow_connections, postgres_database, require_postgres

from hardware.supervisor.settings import SIMULATED_RATE_HZ
from server.supervisor import records
from server.supervisor.channel import ChannelClient, socket_path

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.postgres]
# The console gets 5 s to renew its liveness token here (1 s by default): a click takes
# seconds on a loaded 2-core machine with the browser beside the loop; the deadline and the
# watchdog as in test_console_session.py.
CONSOLE_TIMEOUT_S = 5.0
SUPERVISOR = {
    "console_timeout_s": CONSOLE_TIMEOUT_S,
    "deadline_budget_s": 0.2,
    "watchdog_window_s": 0.2,
}
CAN_KEYS = {"rpdo_timeout_ms": 250}
SIT_DURATION_S = 10.0  # still moving when the database goes and the heartbeat times out
ARM_TIMEOUT_MS = 150_000
# how long the database stays away once the robot holds [s]: past the 3 s that
# RECORD_ATTEMPTS attempts of a record waited before stop 24 (it was then lost)
AWAY_AFTER_HOLD_S = 2.0 * sum(
    records.RECORD_RETRY_PAUSE_S * n for n in range(1, records.RECORD_ATTEMPTS)
)
TABLET = {"width": 1280, "height": 800}
PERIOD_S = 1 / SIMULATED_RATE_HZ  # a sample per cycle of the simulated robot's loop


@pytest.fixture(scope="module")
def database() -> Iterator[str]:
    require_postgres()
    with postgres_database() as url:
        yield url


@pytest.fixture(scope="module")
def robot_service(tmp_path_factory: pytest.TempPathFactory, database: str) -> Iterator[Service]:
    with running_robot_service(
        tmp_path_factory.mktemp("console-db-loss"),
        "console-db-worker",
        SUPERVISOR,
        CAN_KEYS,
        database,
    ) as service:
        yield service


def _wait_session_end(api: httpx.Client, session_id: int, timeout_s: float = 30.0) -> dict:
    """The session once it is no longer ``running`` (the supervisor's recorder writes the end
    when the database takes connections again)."""
    deadline = time.monotonic() + timeout_s
    session = api.get(f"/sessions/{session_id}").raise_for_status().json()
    while session["state"] == "running" and time.monotonic() < deadline:
        time.sleep(0.2)
        session = api.get(f"/sessions/{session_id}").raise_for_status().json()
    return session


def _log_sample_times(api: httpx.Client, session_id: int) -> list[float]:
    """The time [s] of every sample of the session's log, in order."""
    times: list[float] = []
    after = -1
    while after is not None:
        page = api.get(f"/sessions/{session_id}/logs", params={"after_seq": after, "limit": 500})
        body = page.raise_for_status().json()
        for batch in body["batches"]:
            rows = len(batch["measured"])
            times += [batch["t_start_s"] + i * batch["period_s"] for i in range(rows)]
        after = body["next_after_seq"]
    return times


def _supervisor_status(service: Service) -> dict:
    """What the supervisor itself says (its own socket: no database on the way)."""
    return ChannelClient(socket_path(service.data_dir), timeout_s=2.0).call("status")


def test_a_lost_database_mid_motion_stops_the_robot_and_its_stop_still_gets_through(
    robot_service: Service, database: str, browser: Browser, screenshots: Path
) -> None:
    with robot_service.login("ther_a") as api:
        motion = {"type": "sit", "params": {"duration_s": SIT_DURATION_S}}
        session_id = run_flow(api, "P-DBLOSS", motion, timeout_s=300)["session"]["id"]
        # a job that stays queued (no worker left) for the job page to follow
        robot_service.stop_workers()
        patient_id = api.get(f"/sessions/{session_id}").json()["patient_id"]
        queued = api.post("/motions", json={"patient_id": patient_id, "type": "stand"})
        job_id = queued.raise_for_status().json()["job_id"]
    context = browser.new_context(viewport=TABLET)
    try:
        session_page, job_page = context.new_page(), context.new_page()
        log_in(session_page, robot_service.url, "ther_a")
        job_page.goto(f"{robot_service.url}/console/#/jobs/{job_id}")
        expect(job_page.locator("body")).to_contain_text("State: queued")
        run_and_lose_the_database(robot_service, database, session_page, job_page, session_id)
        session_page.screenshot(path=screenshots / "38-stop-without-database.png")
        job_page.screenshot(path=screenshots / "39-job-progress-unreadable.png")
        restored_at = come_back(database, session_page, job_page)
        # what the supervisor recorded while the database was away landed once it was back
        with robot_service.login("ther_a") as api:
            session = _wait_session_end(api, session_id)
            assert session["state"] == "aborted", session
            assert session["end_reason"].startswith("operator_stop by ther_a"), session
            # its end is when the robot stopped, not when the record could be written
            ended_at = datetime.fromisoformat(session["ended_at"])
            assert ended_at < restored_at - timedelta(seconds=AWAY_AFTER_HOLD_S / 2), session
            # and every log batch: reference vs measured with no hole where it was away
            times = _log_sample_times(api, session_id)
            holes = [(a, b) for a, b in pairwise(times) if b - a > 1.5 * PERIOD_S]
            assert times and not holes, holes
        # the session page read its record again by itself: the session as it is now
        expect(session_page.locator("#session-stale")).to_be_hidden(timeout=20_000)
        expect(session_page.locator("#session-badge")).to_have_text("aborted", timeout=20_000)
        expect(session_page.locator("#session-badge")).not_to_have_attribute("data-stale", "true")
        expect(session_page.locator("#end-reason")).to_contain_text("operator_stop by ther_a")
    finally:
        allow_connections(database, allowed=True)
        context.close()  # its telemetry stream would hold the server's shutdown


def run_and_lose_the_database(
    service: Service, database: str, page: Page, job_page: Page, session_id: int
) -> None:
    page.goto(f"{service.url}/console/#/sessions/{session_id}")
    page.click("#preflight-run")
    expect(page.locator("#preflight")).to_contain_text("Pre-flight passed", timeout=ARM_TIMEOUT_MS)
    page.click("#arm")
    expect(page.locator("#robot-state")).to_have_text("armed", timeout=ARM_TIMEOUT_MS)
    page.click("#start")
    expect(page.locator("#robot-state")).to_have_text("active", timeout=20_000)
    assert _supervisor_status(service)["state"] == "active"

    allow_connections(database, allowed=False)
    lost_at = time.monotonic()
    # STOP reaches the supervisor all the same: the API confirmed its login before the
    # database went away (server.api.stop_logins), and the stop needs nothing else of it
    page.click("#stop")
    answer = page.locator("#stop-answer")
    expect(answer).to_have_class("stop-answer ok", timeout=10_000)
    expect(answer).not_to_contain_text("not confirmed")
    status = _supervisor_status(service)
    assert status["state"] in ("stopping", "holding"), status
    assert status.get("last_stop"), status  # the supervisor took this stop
    # at once, not when the console's heartbeat, refused with the database, timed out
    assert time.monotonic() - lost_at < CONSOLE_TIMEOUT_S, status
    # the page sees it through its telemetry, which the supervisor sends, not the database
    expect(page.locator("#robot-state")).to_have_text("holding", timeout=20_000)
    # and says that the session's record beside it is its last read, not the session now
    stale = page.locator("#session-stale")
    expect(stale).to_be_visible(timeout=20_000)
    expect(stale).to_contain_text("The session's record cannot be read right now")
    expect(stale).to_contain_text("comes from the robot")
    # (its last read: "scheduled" or "running", whether the recorder had written the start)
    expect(page.locator("#session-badge")).to_have_attribute("data-stale", "true")

    unreachable = job_page.locator("#job-unreachable")
    expect(unreachable).to_contain_text("The progress cannot be read right now", timeout=30_000)
    expect(unreachable).to_contain_text("tries again every")
    # a read changed nothing: not the sentence of a write that may have to be checked
    expect(unreachable).to_contain_text("nothing was changed")
    expect(unreachable).not_to_contain_text("whether your last change was saved")
    # the database stays away past what the recorder's attempts used to wait (3 s), after
    # the robot's stop events were handed to it
    time.sleep(AWAY_AFTER_HOLD_S)


def come_back(database: str, page: Page, job_page: Page) -> datetime:
    """The database back; when it came back."""
    allow_connections(database, allowed=True)
    restored_at = datetime.now(UTC)
    # the job page reads again within its retry period, and says nothing more
    expect(job_page.locator("#job-unreachable")).to_be_empty(timeout=20_000)
    expect(job_page.locator("body")).to_contain_text("State: queued")
    page.click("#stop")
    answer = page.locator("#stop-answer")
    expect(answer).to_have_class("stop-answer ok", timeout=10_000)
    expect(answer).not_to_contain_text("not confirmed")
    return restored_at
