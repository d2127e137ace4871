"""Batched writing and reading of therapy session logs (reference vs measured samples).

The hardware supervisor calls :func:`append_batch` once per batch (e.g. every 100 ms of
samples at the control rate), never once per sample.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.models import SessionLog
from server.storage.samples import pack_samples, unpack_samples


def append_batch(
    session: Session,
    session_id: int,
    *,
    t_start_s: float,
    period_s: float,
    channels: Sequence[str],
    reference: Sequence[Sequence[float]],
    measured: Sequence[Sequence[float]],
) -> SessionLog:
    """Store one batch; row i of ``reference``/``measured`` is at ``t_start_s + i*period_s`` [s]."""
    if len(reference) != len(measured):
        raise ValueError(
            f"reference has {len(reference)} samples, measured {len(measured)}; they must match"
        )
    last_seq = session.scalar(
        select(func.max(SessionLog.batch_seq)).where(SessionLog.session_id == session_id)
    )
    batch = SessionLog(
        session_id=session_id,
        batch_seq=0 if last_seq is None else last_seq + 1,
        t_start_s=t_start_s,
        period_s=period_s,
        n_samples=len(reference),
        channels=list(channels),
        reference=pack_samples(reference, len(channels)),
        measured=pack_samples(measured, len(channels)),
    )
    session.add(batch)
    session.flush()
    return batch


def read_batches(
    session: Session, session_id: int, *, after_seq: int, limit: int
) -> list[tuple[SessionLog, list[list[float]], list[list[float]]]]:
    """Up to ``limit`` batches after ``after_seq``, each with its unpacked sample rows."""
    rows = session.scalars(
        select(SessionLog)
        .where(SessionLog.session_id == session_id, SessionLog.batch_seq > after_seq)
        .order_by(SessionLog.batch_seq)
        .limit(limit)
    )
    return [
        (
            row,
            unpack_samples(row.reference, len(row.channels)),
            unpack_samples(row.measured, len(row.channels)),
        )
        for row in rows
    ]
