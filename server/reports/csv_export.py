"""A session's samples as CSV, streamed one batch at a time.

Header: ``time_s`` then, per recorded channel, ``{actuator}.{quantity}.reference_{unit}`` and
``{actuator}.{quantity}.measured_{unit}`` with the SI unit (``m``, ``rad``, ``m_per_s``,
``rad_per_s``, ``N``, ``Nm``). One line per recorded row, values with 9 significant digits
(float32 stored, so they read back exactly); a gap in the log is a jump in ``time_s``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from server.db.sessions import Database
from server.reports.channels import parse_channel, unit_suffix
from server.reports.session_data import iter_batches, log_extent


def csv_header(channels: Sequence[str]) -> list[str]:
    """The column names for ``channels`` (time first)."""
    columns = ["time_s"]
    for name in channels:
        suffix = unit_suffix(parse_channel(name).unit)
        columns += [f"{name}.reference_{suffix}", f"{name}.measured_{suffix}"]
    return columns


def stream_csv(db: Database, session_id: int) -> Iterator[bytes]:
    """The CSV file in pieces of one batch each (UTF-8)."""
    channels = log_extent(db, session_id).channels
    yield (",".join(csv_header(channels)) + "\n").encode()
    line = ",".join(["%.9g"] * (1 + 2 * len(channels))) + "\n"
    for batch in iter_batches(db, session_id):
        rows = np.empty((len(batch.reference), 1 + 2 * len(channels)))
        rows[:, 0] = batch.time_s
        rows[:, 1::2] = batch.reference
        rows[:, 2::2] = batch.measured
        # one format for the whole batch; np.savetxt leaves reference cycles that hold
        # every piece until the garbage collector runs (measured: 10 MB for 30 s at 1 kHz)
        yield ((line * len(rows)) % tuple(rows.ravel().tolist())).encode()
