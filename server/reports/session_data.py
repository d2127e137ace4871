"""A session's log batches read page by page, on one session clock, with the gaps between.

The supervisor stores each batch with ``t_start_s``, the motion time of its first row (the
reference's position along the set-point table), and one row per control cycle of
``period_s``. During a stop ramp the table advances slower than the cycles, so a batch after
a ramp starts *before* the previous batch's last row would have been followed. The session
clock keeps one period per recorded cycle: a batch's first row is at
``max(t_start_s, end of the previous batch)`` [s]. A **gap** is missing time: a batch that
starts more than half a period after the previous one ended (a batch lost by a killed
supervisor, or a failed write); the clock jumps over it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select

from server.db.sessions import Database
from server.models import SessionLog

PAGE_BATCHES = 32  # batches read per database round trip (0.1 s each at the default rate)


@dataclass(frozen=True)
class Batch:
    """One log batch: ``reference`` and ``measured`` are ``n x len(channels)`` float32;
    ``t_start_s`` as stored, ``t0_s`` its first row on the session clock [s]."""

    seq: int
    t_start_s: float
    period_s: float
    channels: tuple[str, ...]
    reference: NDArray[np.float32]
    measured: NDArray[np.float32]
    t0_s: float

    @property
    def time_s(self) -> NDArray[np.float64]:
        """Session-clock time of each row [s]."""
        return self.t0_s + self.period_s * np.arange(len(self.reference))

    @property
    def end_s(self) -> float:
        """Time the row after the last would have had [s]."""
        return self.t0_s + self.period_s * len(self.reference)


@dataclass(frozen=True)
class Gap:
    """Missing samples between ``from_s`` (the last row's successor) and ``to_s`` [s]."""

    from_s: float
    to_s: float

    @property
    def duration_s(self) -> float:
        """Length of the gap [s]."""
        return self.to_s - self.from_s


def gap_between(previous: Batch | None, batch: Batch) -> Gap | None:
    """The gap before ``batch`` when it starts later than ``previous`` would have gone on."""
    if previous is None:
        return None
    if batch.t_start_s - previous.end_s > 0.5 * previous.period_s:
        return Gap(previous.end_s, batch.t_start_s)
    return None


def _unpack(blob: bytes, width: int) -> NDArray[np.float32]:
    return np.frombuffer(blob, dtype="<f4").reshape(-1, width)


def iter_batches(db: Database, session_id: int, page: int = PAGE_BATCHES) -> Iterator[Batch]:
    """Every batch of ``session_id`` in order; one short read transaction per ``page``
    batches, so a long export holds neither a connection nor a snapshot between pages."""
    after = -1
    previous_end_s: float | None = None
    columns = (
        SessionLog.batch_seq,
        SessionLog.t_start_s,
        SessionLog.period_s,
        SessionLog.channels,
        SessionLog.reference,
        SessionLog.measured,
    )
    while True:
        with db.session("read") as session:
            rows = session.execute(
                select(*columns)
                .where(SessionLog.session_id == session_id, SessionLog.batch_seq > after)
                .order_by(SessionLog.batch_seq)
                .limit(page)
            ).all()
        for seq, t_start_s, period_s, channels, reference, measured in rows:
            width = len(channels)
            batch = Batch(
                seq,
                t_start_s,
                period_s,
                tuple(channels),
                _unpack(reference, width),
                _unpack(measured, width),
                t_start_s if previous_end_s is None else max(t_start_s, previous_end_s),
            )
            previous_end_s = batch.end_s
            yield batch
        if len(rows) < page:
            return
        after = rows[-1][0]


@dataclass(frozen=True)
class LogExtent:
    """How much a session recorded: batches, sample rows, channels of its first batch."""

    batches: int
    rows: int
    channels: tuple[str, ...]


def log_extent(db: Database, session_id: int) -> LogExtent:
    """Counts of the session's logs (one query) and the channel names of its first batch."""
    with db.session("read") as session:
        batches, rows = session.execute(
            select(
                func.count(SessionLog.id), func.coalesce(func.sum(SessionLog.n_samples), 0)
            ).where(SessionLog.session_id == session_id)
        ).one()
        channels = session.scalar(
            select(SessionLog.channels)
            .where(SessionLog.session_id == session_id)
            .order_by(SessionLog.batch_seq)
            .limit(1)
        )
    return LogExtent(int(batches), int(rows), tuple(channels or ()))
