"""The windowed watchdog: a frozen loop and a skipped checkpoint are both detected."""

from __future__ import annotations

import threading
import time

import pytest

from hardware.pacing import CyclePacer
from hardware.supervisor.watchdog import RECEIVED, SENT, Watchdog

WINDOW_S = 0.02


@pytest.fixture
def tripped():
    reasons: list[str] = []
    event = threading.Event()

    def on_expire(reason: str) -> None:
        reasons.append(reason)
        event.set()

    watchdog = Watchdog(WINDOW_S, on_expire)
    yield watchdog, reasons, event
    watchdog.close()


def test_a_loop_that_keeps_its_rhythm_never_trips(tripped) -> None:
    """A loop paced as the supervisor's is (hardware.pacing: SCHED_FIFO where permitted)."""
    watchdog, reasons, _ = tripped
    with CyclePacer(0.002) as pacer:  # entering collects the garbage: arm after it
        watchdog.arm()
        for _ in range(50):
            pacer.wait()
            watchdog.kick(SENT)
            watchdog.kick(RECEIVED)
        watchdog.disarm()  # before leaving: leaving collects the garbage again
    assert reasons == []


def test_a_frozen_loop_is_detected_within_the_window(tripped) -> None:
    watchdog, reasons, event = tripped
    for _ in range(5):
        watchdog.arm()
        watchdog.kick(SENT)
        frozen_at = time.perf_counter()
        if not watchdog.tripped:
            break
        # this thread lost the CPU for a window between arm() and kick() (a loaded host): the
        # watchdog rightly reported that gap (the kick as late, or no checkpoint); start afresh
        assert len(reasons) == 1, reasons
        reasons.clear()
        event.clear()
    assert event.wait(1.0)
    detected_after = time.perf_counter() - frozen_at
    assert detected_after < WINDOW_S + 0.015  # window + the watchdog's poll and scheduling
    assert "no checkpoint for" in reasons[0]


def test_a_skipped_checkpoint_is_detected_at_once(tripped) -> None:
    watchdog, reasons, event = tripped
    for _ in range(5):
        watchdog.arm()
        watchdog.kick(SENT)
        watchdog.kick(SENT)  # RECEIVED was skipped
        if not reasons or ("late" not in reasons[0] and "no checkpoint" not in reasons[0]):
            break
        # this thread lost the CPU for a window between arm() and the kicks (a loaded host,
        # seen in CI at load 13: "checkpoint late by 21.7 ms"): the watchdog rightly reported
        # that first; start afresh
        reasons.clear()
        event.clear()
    assert reasons == ["checkpoint 1 out of sequence (expected 2)"]


def test_it_reports_once_and_rearms_clean(tripped) -> None:
    watchdog, reasons, _ = tripped
    watchdog.arm()
    watchdog.kick(RECEIVED)
    watchdog.kick(RECEIVED)
    assert len(reasons) == 1 and watchdog.tripped
    watchdog.arm()
    assert not watchdog.tripped
