"""The BLF writer process: python-can's ``BLFWriter`` fed with frames through a pipe.

:class:`hardware.canbus.recorder.BlfRecorder` packs chunks of the loop's frames into a byte
stream (:func:`pack_chunk`: a 4-byte length, then a pickled list of frame tuples; pickle is
C, 0.3 us a frame) and pipes the stream into
``python -m hardware.canbus.blf_writer PATH LEVEL`` (:func:`serve`), its own process:
building python-can's BLF objects costs about 3-5 us a frame in Python and compressing a
128 KB container 0.4-1.4 ms, which a 1 kHz loop cannot absorb, and a thread would take the
GIL from the loop. The process writes until the stream ends (the recorder closed its end),
stops the writer (the last container) and prints ``written N`` or ``failed REASON``.
"""

from __future__ import annotations

import os
import sys

# The writer's priority, applied before python-can loads: below the supervisor (-10) and the
# API (-5, the stop path), beside the set-point builder; a late writer costs only memory.
WRITER_NICE = 5
if __name__ == "__main__":
    os.setpriority(os.PRIO_PROCESS, 0, max(WRITER_NICE, os.getpriority(os.PRIO_PROCESS, 0)))

import pickle  # noqa: E402
import struct  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from typing import BinaryIO  # noqa: E402

import can  # noqa: E402

LENGTH = struct.Struct("<I")  # bytes of the pickled chunk that follows
READ_BYTES = 1 << 16

# timestamp [s, Unix time], channel (0-based bus index), COB-ID, data, is_fd,
# bitrate_switch, is_error_frame, is_rx
Frame = tuple[float, int, int, bytes, bool, bool, bool, bool]


def pack_chunk(stream: bytearray, frames: list[Frame]) -> None:
    """Append a chunk of frames to ``stream``."""
    payload = pickle.dumps(frames, protocol=pickle.HIGHEST_PROTOCOL)
    stream += LENGTH.pack(len(payload))
    stream += payload


def unpack_chunks(stream: bytearray) -> Iterator[Frame]:
    """The frames of the complete chunks at the start of ``stream`` (removed from it); an
    incomplete chunk stays for the next read."""
    offset, size, header = 0, len(stream), LENGTH.size
    try:
        while offset + header <= size:
            (length,) = LENGTH.unpack_from(stream, offset)
            end = offset + header + length
            if end > size:
                break
            yield from pickle.loads(stream[offset + header : end])
            offset = end
    finally:
        del stream[:offset]


def message_of(frame: Frame) -> can.Message:
    """The python-can message of an unpacked frame, as the BLF file holds it."""
    timestamp, channel, cob_id, data, fd, brs, error, rx = frame
    return can.Message(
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


def serve(path: str, stream: BinaryIO, compression_level: int) -> str:
    """Write every frame read from ``stream`` (until its end) to the BLF file ``path``;
    returns the answer line (``written N`` or ``failed REASON``)."""
    written = 0
    try:
        writer = can.BLFWriter(path, compression_level=compression_level)
        pending = bytearray()
        descriptor = stream.fileno()
        while chunk := os.read(descriptor, READ_BYTES):
            pending += chunk
            for frame in unpack_chunks(pending):
                writer.on_message_received(message_of(frame))
                written += 1
        writer.stop()
    except Exception as error:  # the process boundary: the recorder raises RecordingFailed
        return f"failed {type(error).__name__}: {error} after {written} frames"
    if pending:
        return f"failed the stream ended inside a frame ({len(pending)} bytes left)"
    return f"written {written}"


def main() -> None:
    """``python -m hardware.canbus.blf_writer PATH COMPRESSION_LEVEL``: the stream on stdin."""
    path, level = sys.argv[1], int(sys.argv[2])
    print(serve(path, sys.stdin.buffer, level), flush=True)


if __name__ == "__main__":
    main()
