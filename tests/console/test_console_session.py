"""The session page in a real browser against the API, a worker (real fddp solve) and the
hardware supervisor process on the simulated robot (tests/server/service_harness.py).

A therapist plans a sit, approves and schedules it, runs the pre-flight, arms, starts, and
presses STOP mid-motion (while the supervisor is ``active``) with a console request still
hanging; the robot holds and the stop is recorded; the return to standing is planned from
the held pose; the robot is released and the stop acknowledged. Then, on a freshly powered
robot, a second session is stopped from the keyboard (Space). Screenshots of each state go
to build/screenshots/.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from console_service import robot_service as running_robot_service
from console_world import log_in
from playwright.sync_api import Browser, Page, Route, expect
from service_flow import run_flow
from service_harness import Service

pytestmark = [pytest.mark.browser, pytest.mark.slow]
PATIENT = {"code": "P-ROBOT", "height_m": 1.60, "body_mass_kg": 50.0}
# This test holds the console's heartbeats back on purpose while it presses STOP (a request
# that hangs must not delay the stop), and a click takes seconds on a loaded 2-core machine:
# the console gets 10 s here (tests/supervisor/test_supervisor_flow.py gives 5 s for plain
# HTTP). The browser shares the cores with the loop, which then started a cycle 53 ms late:
# the deadline and the watchdog get 0.2 s and the drives' connection-loss time 250 ms above
# them, as in test_supervisor_flow.py. tests/supervisor/test_safety.py and test_watchdog.py
# test these reactions with their defaults on virtual time.
SUPERVISOR = {"console_timeout_s": 10.0, "deadline_budget_s": 0.2, "watchdog_window_s": 0.2}
CAN_KEYS = {"rpdo_timeout_ms": 250}
SIT_DURATION_S = 6.0  # long enough to press STOP while it moves, on a loaded machine
ARM_TIMEOUT_MS = 150_000
TABLET = {"width": 1280, "height": 800}
DESKTOP = {"width": 1920, "height": 1080}


@pytest.fixture(scope="module")
def robot_service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """API, one worker with the real solver, and the supervisor on the simulated robot."""
    with running_robot_service(
        tmp_path_factory.mktemp("console-robot"), "console-robot-worker", SUPERVISOR, CAN_KEYS
    ) as service:
        yield service


def shoot(
    page: Page, folder: Path, name: str, *, desktop: bool = False, full: bool = False
) -> None:
    """What the window shows at tablet size (the stop bar at its bottom) and, with
    ``desktop``, at 1920x1080; with ``full``, the whole page as well."""
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=folder / f"{name}.png")
    if full:
        page.screenshot(path=folder / f"{name}-full.png", full_page=True)
    if desktop:
        page.set_viewport_size(DESKTOP)
        page.screenshot(path=folder / f"{name}-1920.png")
        page.set_viewport_size(TABLET)


def robot_state(page: Page, state: str, timeout_ms: float = 30_000) -> None:
    expect(page.locator("#robot-state")).to_have_text(state, timeout=timeout_ms)


def test_session_page_runs_stops_and_returns_to_standing(
    robot_service: Service, browser: Browser, screenshots: Path
) -> None:
    with robot_service.login("ther_a") as api:
        patient = api.post("/patients", json=PATIENT).json()
    context = browser.new_context(viewport=TABLET)
    try:
        run_the_flow(robot_service, context.new_page(), screenshots, patient)
    finally:
        context.close()  # its telemetry stream would hold the server's shutdown


def run_the_flow(robot_service: Service, page: Page, screenshots: Path, patient: dict) -> None:
    log_in(page, robot_service.url, "ther_a")

    # Plan a sit in the form, follow the solve, review: parameters as a table with units,
    # every validation check in a plain sentence with its engineering name beside it.
    page.goto(f"{robot_service.url}/console/#/patients/{patient['id']}/plan")
    page.fill("#p-duration_s", str(SIT_DURATION_S))
    page.click("#start-solve")
    expect(page.locator("#review")).to_be_visible(timeout=300_000)
    page.click("#review")
    expect(page.locator("#validation")).to_be_visible()
    expect(page.locator("#validation td.fail")).to_have_count(0)
    expect(page.locator("#validation td.unexplained")).to_have_count(0)
    expect(page.locator("#validation [data-check=replay_fell] td.check")).to_contain_text(
        "nobody falls"
    )
    duration = page.locator("#motion-params tr[data-param=duration_s] td")
    expect(duration.nth(1)).to_have_text("6")
    expect(duration.nth(2)).to_have_text("s")
    expect(duration.nth(3)).to_have_text("changed (default 1.5)")
    page.screenshot(path=screenshots / "30-review-parameters-and-checks.png", full_page=True)

    # Approve and schedule: the session page with its stop bar.
    page.click("#approve")
    expect(page.locator("#approval")).to_contain_text("Approved")
    page.click("#schedule button[type=submit]")
    expect(page.locator("h1")).to_contain_text("for P-ROBOT")
    session_id = int(page.url.rsplit("/", 1)[1])
    expect(page.locator("#stop")).to_be_visible()
    expect(page.locator("#estop")).to_be_visible()
    robot_state(page, "inactive")
    expect(page.locator("#start")).to_be_disabled()
    expect(page.locator("#report")).to_contain_text("once the session has run")
    shoot(page, screenshots, "31-session-inactive", desktop=True)

    # Pre-flight: every check passed, each in a sentence, its name and where beside it.
    page.click("#preflight-run")
    expect(page.locator("#preflight")).to_contain_text("Pre-flight passed", timeout=ARM_TIMEOUT_MS)
    rows = page.locator("#preflight-checks tbody tr")
    assert rows.count() >= 12
    expect(page.locator("#preflight-checks tr[data-passed=false]")).to_have_count(0)
    expect(page.locator("#preflight-checks td.unexplained")).to_have_count(0)
    expect(page.locator("[data-check=start_offset_ratio] td.check")).to_contain_text(
        "stands where the motion begins"
    )
    expect(page.locator("[data-check=start_offset_ratio] .check-name")).to_have_text(
        "start_offset_ratio"
    )
    shoot(page, screenshots, "32-session-preflight", full=True)

    # Arm, then start: the live view draws reference and measured per group.
    page.click("#arm")
    robot_state(page, "armed", ARM_TIMEOUT_MS)
    expect(page.locator("#arm")).to_be_disabled()
    expect(page.locator("#start")).to_be_enabled()
    expect(page.locator("#live-plots figure[data-group]")).to_have_count(4)
    shoot(page, screenshots, "33-session-armed")
    held: list[Route] = []
    page.click("#start")
    robot_state(page, "active", 20_000)
    # From now on every heartbeat hangs: STOP must not wait behind it (the supervisor would
    # stop by itself only after its 3 s console timeout).
    page.route("**/api/v1/sessions/*/heartbeat", lambda route: held.append(route))
    deadline = time.monotonic() + 2
    while not held and time.monotonic() < deadline:
        page.wait_for_timeout(20)
    assert held, "no heartbeat was sent while the motion ran"
    page.click("#stop")
    answer = page.locator("#stop-answer")
    expect(answer).to_contain_text("controlled stop", timeout=5_000)
    assert answer.get_attribute("data-state") == "active"  # the stop came mid-motion
    page.unroute("**/api/v1/sessions/*/heartbeat")
    robot_state(page, "holding", 20_000)
    expect(page.locator("#session-state")).to_have_text("aborted", timeout=20_000)
    expect(page.locator("#end-reason")).to_contain_text("operator_stop by ther_a")
    expect(page.locator("#session-events")).to_contain_text("Stopped: operator_stop by ther_a")
    expect(page.locator("#recorded-plots figure[data-group]")).to_have_count(4, timeout=20_000)
    # the session report of the stopped session (rendered by the service: seconds)
    expect(page.locator("#report-link")).to_be_visible(timeout=90_000)
    assert (
        page.locator("#report-link")
        .get_attribute("href")
        .endswith(f"/sessions/{session_id}/report.pdf")
    )
    expect(page.locator("#release")).to_be_disabled()  # until the wearer is secured
    shoot(page, screenshots, "34-session-holding-after-stop", desktop=True, full=True)

    # The return to standing: a stand planned from the robot's measured pose (the API reads
    # the joints from the supervisor); its solve is cancelled (one solve is enough here) unless
    # it has already ended.
    with page.expect_request(lambda r: r.url.endswith("/api/v1/motions")) as request:
        page.click("#return-to-standing")
    body = request.value.post_data_json
    assert body["type"] == "stand" and body["patient_id"] == patient["id"]
    assert body["params"]["start"] == "measured"
    # the API reads the pose from the supervisor, which builds its full model the first time
    expect(page.get_by_role("heading", name="Solving motion")).to_be_visible(timeout=60_000)
    job_id = int(page.url.rsplit("/", 1)[1])
    page.screenshot(path=screenshots / "35-return-to-standing-job.png")
    with robot_service.login("ther_a") as api:
        stand = api.get(f"/motions/{api.get(f'/jobs/{job_id}').json()['motion_request_id']}")
        assert stand.json()["params"]["start"] == "measured"
        assert len(stand.json()["params"]["start_joints_rad"]) == 20  # the held pose
        cancel = api.post(f"/jobs/{job_id}/cancel")  # 409 once the solve has ended anyway
        ended = api.get(f"/jobs/{job_id}").json()["state"] in ("succeeded", "failed", "cancelled")
        assert cancel.status_code == 200 or (cancel.status_code == 409 and ended), cancel.text
    page.goto(f"{robot_service.url}/console/#/sessions/{session_id}")

    # Release, once the wearer is secured: the drives go off.
    robot_state(page, "holding")
    page.check("#secured")
    page.click("#release")
    robot_state(page, "inactive")
    # What the supervisor recorded (the stop; on a loaded machine sometimes a watchdog fault
    # as the loop ends) stays until a person acknowledges it, and blocks any start.
    shoot(page, screenshots, "36-session-released")
    recorded = page.locator("#faults [data-fault]")
    if recorded.count():
        page.click("#acknowledge")
        expect(recorded).to_have_count(0)
    expect(page.locator("#acknowledge")).to_have_count(0)

    # A freshly powered robot, standing again; a new session is stopped with Space.
    robot_service.stop_supervisor()
    robot_service.start_supervisor(can_keys=CAN_KEYS, **SUPERVISOR)
    with robot_service.login("ther_a") as api:
        therapy = api.get(f"/sessions/{session_id}").json()
        second = api.post("/sessions", json={"trajectory_id": therapy["trajectory_id"]}).json()
    page.goto(f"{robot_service.url}/console/#/sessions/{second['id']}")
    robot_state(page, "inactive")
    page.click("#arm")
    robot_state(page, "armed", ARM_TIMEOUT_MS)
    page.click("#start")
    robot_state(page, "active", 20_000)
    page.keyboard.press("Space")  # the focus is still on the (now disabled) Start button
    expect(answer).to_contain_text("controlled stop", timeout=5_000)
    assert answer.get_attribute("data-state") == "active"
    robot_state(page, "holding", 20_000)
    expect(page.locator("#end-reason")).to_contain_text("operator_stop by ther_a", timeout=20_000)
    shoot(page, screenshots, "37-session-keyboard-stop")


def test_a_stop_gets_a_connection_when_other_tabs_hold_the_rest(
    robot_service: Service, browser: Browser
) -> None:
    """Five job pages (each following a queued job's event stream) and the session page
    (its telemetry) hold the six connections a browser opens to one host. A STOP asks the
    other tabs to end what they have in flight, so it is answered at once, and the job pages
    follow again afterwards."""
    with robot_service.login("ther_a") as api:
        session_id = run_flow(api, "P-TABS", {"type": "sit"}, timeout_s=300)["session"]["id"]
        robot_service.stop_workers()  # the jobs below stay queued, their streams open
        patient_id = api.get(f"/sessions/{session_id}").json()["patient_id"]
        jobs = [
            api.post("/motions", json={"patient_id": patient_id, "type": "stand"})
            .raise_for_status()
            .json()["job_id"]
            for _ in range(5)
        ]
    context = browser.new_context(viewport=TABLET)
    try:
        page = context.new_page()
        log_in(page, robot_service.url, "ther_a")
        job_pages = [context.new_page() for _ in jobs]
        for job_page, job_id in zip(job_pages, jobs, strict=True):
            job_page.goto(f"{robot_service.url}/console/#/jobs/{job_id}")
            expect(job_page.locator("body")).to_contain_text("State: queued")
        page.goto(f"{robot_service.url}/console/#/sessions/{session_id}")
        # the robot's state (whatever an earlier test left) through the telemetry, the sixth
        expect(page.locator("#robot-state[data-state]")).to_have_count(1, timeout=30_000)
        page.wait_for_timeout(500)
        page.click("#stop")
        answer = page.locator("#stop-answer")
        # without the other tabs' help it waits for a free connection until its 5 s timeout
        expect(answer).to_have_class("stop-answer ok", timeout=2_000)
        for job_page in job_pages:  # they followed again
            expect(job_page.locator("#job-unreachable")).to_be_empty()
            expect(job_page.locator("body")).to_contain_text("State: queued")
    finally:
        context.close()
