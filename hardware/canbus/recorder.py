"""Recording of the raw CAN traffic to a BLF file (python-can's ``BLFWriter``, in a process).

The loop only appends a small tuple per frame (:meth:`BlfRecorder.record`, 0.3 us);
:meth:`BlfRecorder.write_pending`, which the pacing loop calls in the idle part of a cycle
with a time limit, pickles them in chunks (0.3 us a frame) and hands them to the writer
process (``hardware.canbus.blf_writer``) through a pipe without ever blocking (what a full
pipe does not take waits for the next call). That process builds the BLF objects (3-5 us a
frame) and compresses the containers (0.4-1.4 ms each) on the other core, so none of it
weighs on the loop and no GIL is shared.
:meth:`BlfRecorder.close` hands over the rest, waits until the process has written and
closed the file, and raises :class:`hardware.errors.RecordingFailed` if any frame is
missing: nothing recorded is lost on stop unnoticed. Read back with ``can.LogReader(path)``;
channels are the 0-based bus indices of the layout.

The process is ``python -m hardware.canbus.blf_writer`` (a new interpreter, never a fork of
the multi-threaded supervisor): starting it takes a few milliseconds of the caller; while it
imports python-can (0.2-0.5 s) the frames wait in the pipe and in the recorder.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import can

import hardware
from hardware.canbus.blf_writer import pack_chunk
from hardware.errors import RecordingFailed

COMPRESSION_LEVEL = -1  # zlib's default (6): the writer's core has the time, files are small
CLOSE_TIMEOUT_S = 120.0  # the writer's time to finish a backlog at close [s]
_CHECK_CLOCK_EVERY = 64  # frames packed (one chunk) between two looks at the clock
_SOURCE_ROOT = str(Path(hardware.__file__).resolve().parents[1])  # where ``hardware`` lies


class BlfRecorder:
    """Pack frames in the loop, write them to ``path`` from a writer process."""

    def __init__(self, path: str | Path, compression_level: int = COMPRESSION_LEVEL) -> None:
        self.path = Path(path)
        self._pending: list[tuple] = []  # frames not yet packed
        self._unsent = bytearray()  # packed, not yet in the pipe
        self.frames_recorded = 0
        self.frames_handed_over = 0  # handed to the writer process
        self._broken: str | None = None
        reader, self._descriptor = os.pipe()
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (_SOURCE_ROOT, env.get("PYTHONPATH")) if p)
        try:
            self._process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "hardware.canbus.blf_writer",
                    str(self.path),
                    str(compression_level),
                ],
                stdin=reader,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
        finally:
            os.close(reader)
        os.set_blocking(self._descriptor, False)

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

    def pending(self) -> list[tuple]:
        """The frames not yet handed over, as ``blf_writer.unpack_chunks`` gives them."""
        return list(self._pending)

    def write_pending(self, until_s: float | None = None) -> int:
        """Pack buffered frames until ``time.perf_counter()`` reaches ``until_s`` (all of them
        if None) and hand them to the writer process; returns how many were packed.

        Never blocks: what the pipe does not take now waits for the next call.
        """
        handed = 0
        pending, stream = self._pending, self._unsent
        while pending:
            chunk = pending[:_CHECK_CLOCK_EVERY]
            del pending[:_CHECK_CLOCK_EVERY]
            pack_chunk(stream, chunk)
            handed += len(chunk)
            if until_s is not None and time.perf_counter() >= until_s:
                break
        self.frames_handed_over += handed
        if stream and self._broken is None:
            try:
                sent = os.write(self._descriptor, stream)
            except BlockingIOError:
                sent = 0
            except OSError as error:  # the writer is gone: close() reports it
                self._broken = f"{errno.errorcode.get(error.errno, error.errno)}: {error}"
                sent = len(stream)
            del stream[:sent]
        return handed

    def close(self) -> int:
        """Hand over the rest, wait until the file is written and closed; returns the frames
        written. Raises RecordingFailed if the writer failed or wrote fewer frames."""
        self.write_pending()
        if self._broken is None:
            os.set_blocking(self._descriptor, True)
            while self._unsent and self._broken is None:
                self.write_pending()
        os.close(self._descriptor)
        try:
            out, err = self._process.communicate(timeout=CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._process.kill()
            out, err = self._process.communicate()
        kind, _, value = out.strip().partition(" ")
        if kind == "written" and int(value) == self.frames_recorded:
            return self.frames_recorded
        written = int(value) if kind == "written" else None
        if kind == "written":
            reason = "frames are missing"
        elif kind == "failed":
            reason = value
        else:
            reason = f"the writer exited with {self._process.returncode}: {err.strip()[-500:]}"
        raise RecordingFailed(str(self.path), self._broken or reason, self.frames_recorded, written)
