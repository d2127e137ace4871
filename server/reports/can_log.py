"""The raw CAN traffic the supervisor records per session: ``data_dir/can/session-{id}.blf``
(python-can's BLF writer; ``can.LogReader`` reads it), streamed as it is at the request."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from server.errors import NotFound

PIECE_BYTES = 64 * 1024


class NoCanLog(NotFound):
    """The session recorded no CAN traffic (it was never armed, or not on this service)."""

    def __init__(self, session_id: int) -> None:
        super().__init__("CAN log of session", session_id)
        self.message = (
            f"session {session_id} recorded no CAN traffic: it was never armed on this "
            "service's supervisor"
        )
        self.args = (self.message,)


def can_log_path(data_dir: Path, session_id: int) -> Path:
    """Where the supervisor writes the BLF file of ``session_id``."""
    return data_dir / "can" / f"session-{session_id}.blf"


def stream_file(path: Path, size: int) -> Iterator[bytes]:
    """The first ``size`` bytes of ``path`` in pieces: the size at the request, since the
    supervisor may still be appending while the robot holds after the session."""
    with path.open("rb") as file:
        left = size
        while left > 0:
            piece = file.read(min(PIECE_BYTES, left))
            if not piece:
                return
            left -= len(piece)
            yield piece


def open_can_log(data_dir: Path, session_id: int) -> tuple[Path, int]:
    """The session's BLF path and its size now [bytes]; NoCanLog when there is none."""
    path = can_log_path(data_dir, session_id)
    if not path.is_file():
        raise NoCanLog(session_id)
    return path, path.stat().st_size
