"""A windowed watchdog on the loop: checkpoints in sequence, each within a time window.

The loop passes two checkpoints per cycle, ``SENT`` after the commands left and
``RECEIVED`` after the status was read, always in that order. The watchdog reports a
*skipped* checkpoint (the sequence broke) at once, and a *frozen* loop (no checkpoint for
``window_s``) from its own thread, within the window plus one poll of ``poll_s``
(IEC 61508-2 Table A.10: time window and logical sequence, high diagnostic coverage).
Its thread runs SCHED_FIFO one step above the loop where the process may (root or
CAP_SYS_NICE), so ordinary load on the machine does not delay the detection.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable

SENT, RECEIVED = 1, 2
PRIORITY = 51  # SCHED_FIFO priority of the watchdog's thread: above the loop's (pacing: 50)


class Watchdog:
    """Call :meth:`kick` at each checkpoint; ``on_expire(reason)`` is called once per fault."""

    def __init__(
        self,
        window_s: float,
        on_expire: Callable[[str], None],
        clock: Callable[[], float] = time.perf_counter,
        poll_s: float = 0.002,
    ) -> None:
        self.window_s = window_s
        self.poll_s = poll_s
        self._on_expire = on_expire
        self._clock = clock
        self._expected = SENT
        self._last_s = clock()
        self._tripped = False
        self._armed = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def arm(self) -> None:
        """Start watching (from now: the first checkpoint due within the window)."""
        self._last_s, self._expected, self._tripped, self._armed = self._clock(), SENT, False, True
        if self._thread is None:
            self._thread = threading.Thread(target=self._watch, name="watchdog", daemon=True)
            self._thread.start()

    def disarm(self) -> None:
        """Stop watching (the loop ended on purpose)."""
        self._armed = False

    def kick(self, checkpoint: int) -> None:
        """The loop passed ``checkpoint`` (SENT or RECEIVED)."""
        now = self._clock()
        if not self._armed:
            self._expected = RECEIVED if checkpoint == SENT else SENT
            self._last_s = now
            return
        if checkpoint != self._expected:
            self._trip(f"checkpoint {checkpoint} out of sequence (expected {self._expected})")
        elif now - self._last_s > self.window_s:
            self._trip(f"checkpoint late by {(now - self._last_s) * 1e3:.1f} ms")
        self._expected = RECEIVED if checkpoint == SENT else SENT
        self._last_s = now

    def _trip(self, reason: str) -> None:
        if not self._tripped:
            self._tripped = True
            self._on_expire(reason)

    def _watch(self) -> None:
        # this thread only (Linux: 0 is the calling thread); not permitted: normal priority
        with contextlib.suppress(PermissionError, AttributeError, OSError):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
        while not self._stop.wait(self.poll_s):
            if self._armed and not self._tripped:
                silent = self._clock() - self._last_s
                if silent > self.window_s:
                    window_ms = self.window_s * 1e3
                    self._trip(
                        f"no checkpoint for {silent * 1e3:.1f} ms (window {window_ms:.0f} ms)"
                    )

    @property
    def tripped(self) -> bool:
        """Whether the watchdog has reported a fault since it was armed."""
        return self._tripped

    def close(self) -> None:
        """End the watchdog's thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
