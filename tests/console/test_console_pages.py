"""The console in a real browser on the shared service: roles through the UI, CSRF on every
state-changing request, sentences instead of stack traces or JSON, inactivity expiry, the
admin's pages and the engineer's view. Screenshots go to build/screenshots/."""

from __future__ import annotations

import json
import re
import sqlite3
import threading
import time
from pathlib import Path

import pytest
from console_world import World, log_in
from playwright.sync_api import BrowserContext, Page, Request, Response, expect

from server.settings import Settings

pytestmark = pytest.mark.browser

RAW = re.compile(r'\{"detail"|Traceback|"code":|Internal Server Error')


def assert_no_raw_error(page: Page) -> None:
    text = page.inner_text("body")
    assert not RAW.search(text), text[:500]


def test_another_therapists_patient_is_refused_in_sentences(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    page = tablet.new_page()
    log_in(page, world.service.url, "ther_b")
    expect(page.locator("#patients")).to_contain_text("P-OTHER")
    expect(page.locator("#patients")).not_to_contain_text(world.patient_code)
    for hash_path in (
        f"#/patients/{world.patient_id}",
        f"#/trajectories/{world.trajectory_id}",
        f"#/patients/{world.patient_id}/plan",
    ):
        page.goto(f"{world.service.url}/console/{hash_path}")
        expect(page.get_by_role("alert").first).to_contain_text("not yours")
        assert_no_raw_error(page)
    page.screenshot(path=screenshots / "20-refused-other-therapists-patient.png")
    page.goto(f"{world.service.url}/console/preview/{world.trajectory_id}")
    expect(page.get_by_role("alert")).to_contain_text("not yours")
    for hash_path in ("#/no/such/page", "#/sessions/999999", "#/admin/users"):
        page.goto(f"{world.service.url}/console/{hash_path}")
        expect(page.locator("main h1")).to_be_visible()
        assert_no_raw_error(page)


def test_an_engineer_reviews_but_cannot_approve(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    page = tablet.new_page()
    log_in(page, world.service.url, "engineer")
    expect(page.locator("#jobs")).to_be_visible()
    page.screenshot(path=screenshots / "21-engineer-jobs.png", full_page=True)
    page.goto(f"{world.service.url}/console/#/trajectories/{world.trajectory_id}")
    expect(page.locator("#validation")).to_be_visible()
    expect(page.locator("#approval")).to_contain_text("Only a therapist")
    expect(page.locator("#approve")).to_have_count(0)
    page.goto(f"{world.service.url}/console/#/patients")
    expect(page.locator("main")).to_contain_text("for the therapist role")


def test_every_state_changing_request_carries_the_csrf_token(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    page = tablet.new_page()
    unsafe: list[Request] = []
    page.on(
        "request",
        lambda r: unsafe.append(r) if "/api/v1/" in r.url and r.method != "GET" else None,
    )
    log_in(page, world.service.url, "ther_a")
    page.fill("#f-code", "P-CSRF")
    page.fill("#f-height_m", "1.6")
    page.fill("#f-body_mass_kg", "60")
    page.click("#new-patient button[type=submit]")
    expect(page.get_by_role("heading", name="Patient P-CSRF")).to_be_visible()
    page.click("#plan-motion")
    page.click("#plan-form button[type=submit]")
    expect(page.get_by_role("heading", name="Solving motion")).to_be_visible()
    page.click("#cancel-job")
    expect(page.locator("#outcome")).to_contain_text(re.compile("cancelled|solved"))
    page.goto(f"{world.service.url}/console/#/trajectories/{world.other_trajectory_id}")
    page.click("#approve")
    expect(page.locator("#schedule")).to_be_visible()
    page.click("#schedule button[type=submit]")
    expect(page.locator("#supervisor-controls")).to_be_visible()
    page.click("#logout")
    expect(page.get_by_text("You have logged out.")).to_be_visible()
    posts = {(r.method, re.sub(r"/\d+", "/{id}", r.url.split("/api/v1")[1])) for r in unsafe}
    assert {
        ("POST", "/auth/login"),
        ("POST", "/patients"),
        ("POST", "/motions"),
        ("POST", "/jobs/{id}/cancel"),
        ("POST", "/trajectories/{id}/approval"),
        ("POST", "/sessions"),
        ("POST", "/auth/logout"),
    } <= posts
    for request in unsafe:
        if request.url.endswith("/auth/login"):
            continue  # no session yet: nothing to forge
        assert request.headers.get("x-csrf-token"), f"{request.method} {request.url}"
    # and a request without it, from the page's own origin, is refused
    log_in(page, world.service.url, "ther_a")
    status = page.evaluate(
        """() => fetch('/api/v1/patients', {method: 'POST', credentials: 'same-origin',
             headers: {'Content-Type': 'application/json'},
             body: JSON.stringify({code: 'P-FORGED', height_m: 1.7, body_mass_kg: 70})})
           .then(r => r.status)"""
    )
    assert status == 403


def test_admin_pages_use_csrf_and_show_the_verified_audit_log(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    page = tablet.new_page()
    unsafe: list[Request] = []
    page.on(
        "request",
        lambda r: unsafe.append(r) if "/api/v1/" in r.url and r.method != "GET" else None,
    )
    log_in(page, world.service.url, "admin")
    page.fill("#new-user #f-username", "e.temp")
    page.fill("#new-user #f-password", "temporary-passphrase")
    page.select_option("#new-user #f-role", "engineer")
    page.click("#new-user button[type=submit]")
    row = page.locator("tr[data-user='e.temp']")
    expect(row).to_be_visible()
    row.locator("button[data-action=revoke]").click()
    expect(page.get_by_text("Every login of e.temp was ended.")).to_be_visible()
    row.locator("button[data-action=toggle-active]").click()
    expect(page.locator("tr[data-user='e.temp']")).to_contain_text("deactivated")
    page.fill("#assign #f-patient_id", str(world.ther_b_patient_id))
    page.locator("#assign label", has_text="ther_b").locator("input").check()
    page.click("#assign button[type=submit]")
    assigned = f"Patient #{world.ther_b_patient_id} now has 1 therapist(s)."
    expect(page.get_by_text(assigned)).to_be_visible()
    page.fill("#new-user #f-username", "x")
    page.click("#new-user button[type=submit]")
    expect(page.locator("#new-user [data-field=username] .error")).not_to_be_empty()
    page.screenshot(path=screenshots / "22-admin-users-actions.png", full_page=True)
    page.click("#nav >> text=Audit log")
    expect(page.locator(".message.ok")).to_contain_text("The audit chain verifies")
    expect(page.locator("#audit")).to_contain_text("user.update")
    page.screenshot(path=screenshots / "23-admin-audit.png", full_page=True)
    assert unsafe and all(
        r.headers.get("x-csrf-token") for r in unsafe if not r.url.endswith("/auth/login")
    )


def test_inactivity_expiry_is_shown(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    page = tablet.new_page()
    page.clock.install()
    log_in(page, world.service.url, "ther_a")
    # every answer renews the console's idea of the last activity: the start page's requests
    # must be answered before the clock jumps (a late one, on a loaded machine, would renew
    # it at the jumped time and hide the warning)
    expect(page.locator("main table")).to_contain_text("P-SHARED")
    page.wait_for_load_state("networkidle")
    page.clock.run_for(900_000 - 50_000)  # 50 s before the 900 s inactivity timeout
    expect(page.locator("#banner")).to_contain_text("You will be logged out in")
    page.screenshot(path=screenshots / "24-inactivity-warning.png")
    page.clock.run_for(60_000)
    expect(page.get_by_text("Your login expired after inactivity.")).to_be_visible()
    expect(page.get_by_role("heading", name="Log in")).to_be_visible()
    page.screenshot(path=screenshots / "25-inactivity-expired.png")


def test_a_revoked_login_is_said_not_silent(world: World, tablet: BrowserContext) -> None:
    page = tablet.new_page()
    log_in(page, world.service.url, "ther_b")
    with world.service.api("admin") as admin:
        users = {u["username"]: u["id"] for u in admin.get("/users").json()}
        admin.post(f"/users/{users['ther_b']}/revoke-sessions").raise_for_status()
    page.click("#nav >> text=Sessions")
    expect(page.get_by_text("Your login has ended")).to_be_visible()
    expect(page.get_by_role("heading", name="Log in")).to_be_visible()


BUSY_S = Settings.model_fields["sqlite_busy_timeout_ms"].default / 1000


def _hold_write_lock(world: World, seconds: float) -> threading.Event:
    """Another process's writer holds the SQLite write lock ``seconds`` from now; the event
    is set once it let go."""
    locked, held = threading.Event(), threading.Event()

    def hold() -> None:
        holder = sqlite3.connect(world.service.data_dir / "exo.sqlite", isolation_level=None)
        holder.execute("BEGIN IMMEDIATE")
        locked.set()
        time.sleep(seconds)
        holder.execute("ROLLBACK")
        holder.close()
        held.set()

    threading.Thread(target=hold, daemon=True).start()
    assert locked.wait(10)
    return held


def _patient_posts(page: Page) -> list[tuple[str, int]]:
    """(code, status) of every answered ``POST /patients`` of ``page``, in order."""
    answers: list[tuple[str, int]] = []

    def seen(response: Response) -> None:
        request = response.request
        if request.method == "POST" and request.url.endswith("/api/v1/patients"):
            answers.append((json.loads(request.post_data or "{}").get("code"), response.status))

    page.on("response", seen)
    return answers


CALL_API = """async ([name, code]) => {
  const api = await import("/console/js/api.js");  // the console's own module instance
  try {
    await api[name]("/patients", { code, height_m: 1.7, body_mass_kg: 70 });
    return "registered";
  } catch (failure) {
    return failure.aborted ? "aborted" : failure.sentence;
  }
}"""

STOP_AT_FIRST_BUSY_ANSWER = """async (code) => {
  const api = await import("/console/js/api.js");
  let stoppedAt = null;
  new PerformanceObserver((entries, observer) => {  // the first answer arrived: a busy one
    if (entries.getEntries().some((e) => e.name.endsWith("/api/v1/patients"))) {
      observer.disconnect();
      stoppedAt = performance.now();
      api.sendStop(1).catch(() => {});
    }
  }).observe({ type: "resource" });
  let outcome;
  try {
    await api.postAgainIfBusy("/patients", { code, height_m: 1.7, body_mass_kg: 70 });
    outcome = "registered";
  } catch (failure) {
    outcome = failure.aborted ? "aborted" : failure.sentence;
  }
  return [outcome, stoppedAt === null ? null : performance.now() - stoppedAt];
}"""


def test_a_busy_database_is_waited_out_for_data_never_for_the_rest_and_a_stop_ends_the_wait(
    world: World, tablet: BrowserContext, screenshots: Path
) -> None:
    """Another process holds the SQLite write lock past the busy timeout. A registration
    answers 503 ``database_busy``, the console sends it again after its Retry-After and the
    patient is registered with no error shown; a write not marked as repeatable (a robot
    command's kind) is sent once and its sentence shown; a stop during the wait ends it and
    nothing is sent after the stop."""
    page = tablet.new_page()
    log_in(page, world.service.url, "ther_a")
    page.goto(f"{world.service.url}/console/#/patients")
    expect(page.get_by_role("heading", name="Your patients")).to_be_visible()
    page.wait_for_load_state("networkidle")
    page.fill("#f-code", "P-BUSY")
    page.fill("#f-height_m", "1.70")
    page.fill("#f-body_mass_kg", "70")
    posts = _patient_posts(page)

    # one busy answer for the plain write, then one for the registration's first attempt
    held = _hold_write_lock(world, 2 * BUSY_S + 0.5)
    once = page.evaluate(CALL_API, ["post", "P-ONCE"])
    assert "database is busy" in once, once
    page.click("#new-patient button[type=submit]")
    expect(page.get_by_role("heading", name="Patient P-BUSY")).to_be_visible(
        timeout=BUSY_S * 1000 + 20_000
    )
    assert held.is_set()
    assert posts == [("P-ONCE", 503), ("P-BUSY", 503), ("P-BUSY", 201)], posts
    assert_no_raw_error(page)
    page.screenshot(path=screenshots / "26-registered-behind-a-busy-database.png")

    posts.clear()
    held = _hold_write_lock(world, BUSY_S + 2.5)
    outcome, after_stop_ms = page.evaluate(STOP_AT_FIRST_BUSY_ANSWER, "P-STOPPED")
    assert outcome == "aborted" and after_stop_ms is not None
    assert after_stop_ms < 500, after_stop_ms  # the wait ends with the stop, not after it
    held.wait(10)
    time.sleep(1.5)  # the wait would have ended and the request gone out again by now
    assert posts == [("P-STOPPED", 503)], posts
    codes = [p["code"] for p in page.evaluate("fetch('/api/v1/patients').then(r => r.json())")]
    assert "P-STOPPED" not in codes and "P-ONCE" not in codes and "P-BUSY" in codes
