"""The whole flow in a real browser against a fresh ``exo up`` (real solver, fddp).

The admin's first login with the printed one-time password and the forced password change,
a therapist account; the therapist logs in, registers a patient, plans a sit (a field error
from the API's 422 first), watches the progress, reviews it (the 3D preview canvas draws the
mechanism: checked on the screenshot's pixels), approves and schedules it. Each page's
screenshot goes to build/screenshots/.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from console_service import RunningService, fresh_env, start_exo_up
from console_world import VIEWPORT
from pixels import ROD_ORANGE, SPINE_BLUE, count_colour
from playwright.sync_api import Browser, Frame, Page, expect

pytestmark = [pytest.mark.browser, pytest.mark.slow]

ADMIN_PASSWORD = "admin-chose-this-passphrase"
THERAPIST_PASSWORD = "therapist-initial-passphrase"


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningService]:
    """``exo up`` on an empty data folder, exactly as ``bash run.sh`` starts it."""
    data_dir = tmp_path_factory.mktemp("console-fresh")
    service = start_exo_up(data_dir, fresh_env(data_dir))
    yield service
    service.stop()


def preview_frame(page: Page, timeout_s: float = 60) -> Frame:
    """The preview iframe's frame once it shows the preview's page: the first preview starts
    the preview process, whose imports take seconds, so the iframe may still be loading when
    the rest of the review page has drawn (it was hidden while the wearer's hybrid model took
    the API 2.2-2.6 s to build for the actuator plots)."""
    element = page.locator("#preview").element_handle(timeout=timeout_s * 1000)
    frame = element.content_frame()
    assert frame is not None, "the review page has no preview iframe"
    frame.wait_for_url(lambda url: "/console/preview/" in url, timeout=timeout_s * 1000)
    return frame


def wait_for_drawn_mechanism(page: Page, timeout_s: float = 90) -> bytes:
    """Screenshot of the preview iframe once the mechanism's colours are on its canvas."""
    frame_element = page.locator("#preview")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        png = frame_element.screenshot()
        if count_colour(png, SPINE_BLUE) > 30 and count_colour(png, ROD_ORANGE) > 30:
            return png
        time.sleep(1)
    raise AssertionError("the 3D preview did not draw the mechanism")


def test_first_login_to_scheduled_session(
    fresh: RunningService, browser: Browser, screenshots: Path
) -> None:
    assert fresh.one_time_password, fresh.output()
    assert f"{fresh.url}/console/" in fresh.output()
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()

    # The admin's first login: the one-time password forces a password change.
    page.goto(fresh.console)
    expect(page.get_by_role("heading", name="Log in")).to_be_visible()
    page.screenshot(path=screenshots / "01-login.png")
    page.fill("#f-username", "admin")
    page.fill("#f-password", fresh.one_time_password)
    page.click("form button[type=submit]")
    expect(page.get_by_role("heading", name="Choose your own password")).to_be_visible()
    page.screenshot(path=screenshots / "02-forced-password-change.png")
    page.goto(f"{fresh.console}#/admin/users")  # nothing else works until it is changed
    expect(page.get_by_role("heading", name="Choose your own password")).to_be_visible()
    page.fill("#f-current_password", fresh.one_time_password)
    page.fill("#f-new_password", ADMIN_PASSWORD)
    page.fill("#f-repeat", ADMIN_PASSWORD)
    page.click("form button[type=submit]")
    expect(page.locator("#users")).to_be_visible()

    # The admin creates a therapist.
    page.fill("#new-user #f-username", "t.mueller")
    page.fill("#new-user #f-password", THERAPIST_PASSWORD)
    page.select_option("#new-user #f-role", "therapist")
    page.click("#new-user button[type=submit]")
    expect(page.locator("tr[data-user='t.mueller']")).to_contain_text("therapist")
    page.screenshot(path=screenshots / "03-admin-users.png", full_page=True)
    page.click("#logout")
    expect(page.get_by_text("You have logged out.")).to_be_visible()

    # The therapist registers a patient.
    page.fill("#f-username", "t.mueller")
    page.fill("#f-password", THERAPIST_PASSWORD)
    page.click("form button[type=submit]")
    expect(page.get_by_role("heading", name="Your patients")).to_be_visible()
    page.fill("#f-code", "P-0042")
    page.fill("#f-height_m", "1.74")
    page.fill("#f-body_mass_kg", "71.5")
    page.screenshot(path=screenshots / "04-patients.png", full_page=True)
    page.click("#new-patient button[type=submit]")
    expect(page.get_by_role("heading", name="Patient P-0042")).to_be_visible()

    # Plan a sit: the form comes from the solver's definitions; a bad value is named.
    page.click("#plan-motion")
    form = page.locator("#plan-form[data-type=sit]")
    expect(form).to_be_visible()
    expect(page.locator("#p-duration_s")).to_have_value("1.5")
    expect(page.locator("[data-field=duration_s] .help")).to_contain_text("From 0.5 to 10 s")
    page.fill("#p-duration_s", "50")
    page.click("#start-solve")
    error = page.locator("[data-field=duration_s] .error")
    expect(error).to_have_text("50 s is outside [0.5, 10] s.")
    page.screenshot(path=screenshots / "05-plan-field-error.png", full_page=True)
    page.fill("#p-duration_s", "1.5")
    page.check("input[name=backend][value=fddp]")
    page.click("#start-solve")

    # Live progress from the event stream, then the review.
    expect(page.get_by_role("heading", name="Solving motion")).to_be_visible()
    page.screenshot(path=screenshots / "06-job-progress.png")
    expect(page.locator("#review")).to_be_visible(timeout=120_000)
    expect(page.locator("#fraction")).to_have_text("100 %")
    assert page.inner_text("#iteration") not in ("", "—")
    page.screenshot(path=screenshots / "07-job-succeeded.png")
    page.click("#review")
    expect(page.locator("#validation")).to_be_visible()
    expect(page.locator("#validation td.fail")).to_have_count(0)
    expect(page.locator("#joint-plots svg path").first).to_be_visible()
    expect(page.locator("#actuator-plots svg").first).to_be_visible(timeout=60_000)
    preview = preview_frame(page)
    expect(preview.get_by_text("Sit for patient P-0042")).to_be_visible(timeout=60_000)
    png = wait_for_drawn_mechanism(page)
    (screenshots / "08-preview-canvas.png").write_bytes(png)
    page.screenshot(path=screenshots / "09-review.png", full_page=True)

    # Approve what was shown, then schedule it.
    shown = page.inner_text("#shown-hash").strip()
    with page.expect_request(lambda r: r.url.endswith("/approval")) as approval:
        page.click("#approve")
    assert approval.value.post_data_json == {"content_hash": shown}
    expect(page.locator("#approval")).to_contain_text("Approved")
    page.fill("#schedule #f-notes", "first sit with the exoskeleton")
    page.click("#schedule button[type=submit]")
    expect(page.get_by_role("heading", name="Session #1 for P-0042")).to_be_visible()
    expect(page.locator("#supervisor-controls")).to_be_visible()
    expect(page.locator("#stop")).to_be_visible()  # the session page's stop bar
    expect(page.locator("#session-state")).to_have_text("scheduled")
    page.screenshot(path=screenshots / "10-session.png", full_page=True)

    # The patient's history shows what happened.
    page.click("text=← Patient P-0042")
    expect(page.locator("#motions")).to_contain_text("sit")
    expect(page.locator("#sessions")).to_contain_text("Session #1")
    page.screenshot(path=screenshots / "11-patient-history.png", full_page=True)
    context.close()

    # exo up started the preview process with the first preview and stops it with itself.
    preview_pid = fresh.preview_pid()
    fresh.stop()
    assert fresh.process.returncode == 0, fresh.output()
    assert not Path(f"/proc/{preview_pid}").exists()
    assert not (fresh.data_dir / "preview" / "address.json").exists()
