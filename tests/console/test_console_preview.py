"""The 3D preview process: per-browser scenes, and previews opened and closed in a row
leave no scene, thread, file descriptor, connection or hand-over file behind."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from console_world import VIEWPORT, World, log_in
from playwright.sync_api import Browser, Page, expect

from console.preview import spool

pytestmark = pytest.mark.browser


def open_preview(page: Page, world: World, trajectory_id: int) -> None:
    """Load a preview page and wait until its scene's panel shows the trajectory's title."""
    page.goto(f"{world.service.url}/console/preview/{trajectory_id}")
    expect(page.get_by_text(f"trajectory {trajectory_id}")).to_be_visible(timeout=60_000)


def threads(pid: int) -> int:
    return len(list(Path(f"/proc/{pid}/task").iterdir()))


def descriptors(pid: int) -> int:
    return len(list(Path(f"/proc/{pid}/fd").iterdir()))


def established(port: int) -> int:
    """Established TCP connections to loopback ``port`` (as seen in /proc/net/tcp)."""
    count = 0
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        if state == "01" and int(local.split(":")[1], 16) == port:
            count += 1
    return count


def settled(probe, expected, timeout_s: float = 20):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = probe()
        if expected(value):
            return value
        time.sleep(0.25)
    return probe()


def press_play(page: Page) -> None:
    """Press Play until the button reads Pause.

    A press can be lost: seen once in CI, the label stayed Play for 5 s while the speed
    change just before it had arrived. The likely cause is viser's "software WebGL"
    notification, which slides in over the panel a moment after the scene loads in
    headless chromium. A press that arrives turns the label within a round trip, so
    pressing again after 10 s without that answer does not pause a playing scene.
    """
    for _ in range(3):
        page.get_by_role("button", name="Play").click()
        try:
            expect(page.get_by_role("button", name="Pause")).to_be_visible(timeout=10_000)
            return
        except AssertionError:
            continue
    expect(page.get_by_role("button", name="Pause")).to_be_visible()


def test_two_browsers_see_their_own_scenes(world: World, browser: Browser) -> None:
    first, second = (browser.new_context(viewport=VIEWPORT) for _ in range(2))
    try:
        pages = [context.new_page() for context in (first, second)]
        for page in pages:
            log_in(page, world.service.url, "ther_a")
        open_preview(pages[0], world, world.trajectory_id)
        open_preview(pages[1], world, world.other_trajectory_id)
        expect(pages[0].get_by_text(f"trajectory {world.other_trajectory_id}")).to_have_count(0)
        expect(pages[1].get_by_text(f"trajectory {world.trajectory_id}")).to_have_count(0)
        pages[0].get_by_role("button", name="0.25x").click()  # 6 s of play for a 1.5 s sit
        expect(pages[0].get_by_text("Speed: 0.25x")).to_be_visible()
        press_play(pages[0])  # one plays, the other does not
        expect(pages[1].get_by_role("button", name="Play")).to_be_visible()
    finally:
        first.close()
        second.close()


def test_previews_opened_and_closed_in_a_row_leak_nothing(world: World, browser: Browser) -> None:
    context = browser.new_context(viewport=VIEWPORT)
    login = context.new_page()
    log_in(login, world.service.url, "ther_a")
    page = context.new_page()
    open_preview(page, world, world.trajectory_id)  # warm-up: pools and caches fill once
    page.close()
    pid = world.service.preview_pid()
    port = spool.read_address(world.service.data_dir).port
    assert settled(lambda: established(port), lambda n: n == 0) == 0
    baseline_threads, baseline_fds = threads(pid), descriptors(pid)
    for round_ in range(3):
        page = context.new_page()
        open_preview(page, world, world.trajectory_id if round_ % 2 else world.other_trajectory_id)
        assert established(port) == 1
        page.close()
    context.close()
    assert settled(lambda: established(port), lambda n: n == 0) == 0
    assert settled(lambda: threads(pid), lambda n: n <= baseline_threads) <= baseline_threads
    assert settled(lambda: descriptors(pid), lambda n: n <= baseline_fds) <= baseline_fds
    assert spool.pending(world.service.data_dir) == 0
    assert spool.read_address(world.service.data_dir).pid == pid  # the same process throughout
