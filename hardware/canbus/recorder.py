"""Recording of the raw CAN traffic to a BLF file (python-can's ``BLFWriter``).

The loop only appends a small tuple per frame (:meth:`BlfRecorder.record`); the frames are
turned into BLF objects by :meth:`BlfRecorder.write_pending`, which the pacing loop calls in
the idle part of a cycle with a time limit, and by :meth:`BlfRecorder.close`. No thread, so
no GIL hand-off can delay the loop. Read back with ``can.LogReader(path)``; channels are the
0-based bus indices of the layout.
"""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import can

_CHECK_CLOCK_EVERY = 32  # frames written between two looks at the clock


class BlfRecorder:
    """Buffer frames in the loop, write them to ``path`` off the hot path."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._writer = can.BLFWriter(str(self.path))
        self._pending: deque[tuple] = deque()
        self.frames_recorded = 0
        self.frames_written = 0

    def record(self, channel: int, message: can.Message, is_rx: bool, timestamp: float) -> None:
        """Remember one frame (a copy of its data) seen at ``timestamp`` [s, Unix time]."""
        self._pending.append(
            (
                timestamp,
                channel,
                message.arbitration_id,
                bytes(message.data),
                message.is_fd,
                message.bitrate_switch,
                message.is_error_frame,
                is_rx,
            )
        )
        self.frames_recorded += 1

    def write_pending(self, until_s: float | None = None) -> int:
        """Write buffered frames until ``time.perf_counter()`` reaches ``until_s`` (all of
        them if None); returns how many were written."""
        written = 0
        pending, writer = self._pending, self._writer
        while pending:
            timestamp, channel, cob_id, data, fd, brs, error, rx = pending.popleft()
            writer.on_message_received(
                can.Message(
                    timestamp=timestamp,
                    arbitration_id=cob_id,
                    is_extended_id=False,
                    data=data,
                    is_fd=fd,
                    bitrate_switch=brs,
                    is_error_frame=error,
                    is_rx=rx,
                    channel=channel,
                )
            )
            written += 1
            if (
                until_s is not None
                and written % _CHECK_CLOCK_EVERY == 0
                and time.perf_counter() >= until_s
            ):
                break
        self.frames_written += written
        return written

    def close(self) -> int:
        """Write everything still buffered and close the file; returns the frames written."""
        self.write_pending()
        self._writer.stop()
        return self.frames_written
