"""Reference vs measured samples in batches, handed off the loop without blocking it.

The loop writes one row per cycle into a preallocated batch (no allocation per cycle); a
full batch (``batch_rows``, e.g. 100 ms of cycles) goes into a queue that a writer thread of
the process drains into the session logs. A process killed with ``kill -9`` loses at most
the batch being filled and the ones still queued, which :meth:`SampleRecorder.flush` keeps
short by handing off every ``batch_rows`` cycles.
"""

from __future__ import annotations

import queue
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

QUANTITIES = ("position", "velocity", "force")


def channel_names(actuator_names: tuple[str, ...]) -> tuple[str, ...]:
    """``{actuator}.{quantity}`` for position [m|rad], velocity [m/s|rad/s], force [N|Nm]."""
    return tuple(f"{name}.{quantity}" for quantity in QUANTITIES for name in actuator_names)


@dataclass(frozen=True)
class SampleBatch:
    """Rows of reference and measured channels; row i is at ``t_start_s + i * period_s``."""

    session_id: int
    t_start_s: float
    period_s: float
    channels: tuple[str, ...]
    reference: NDArray[np.float64]
    measured: NDArray[np.float64]


class SampleRecorder:
    """One session's samples: :meth:`record` per cycle, full batches go to ``batches``."""

    def __init__(
        self,
        session_id: int,
        actuator_names: tuple[str, ...],
        period_s: float,
        batch_rows: int,
        batches: queue.Queue[SampleBatch],
    ) -> None:
        self.session_id = session_id
        self.channels = channel_names(actuator_names)
        self.period_s = period_s
        self.batch_rows = batch_rows
        self.batches = batches
        width = len(self.channels)
        self._reference = np.zeros((batch_rows, width))
        self._measured = np.zeros((batch_rows, width))
        self._rows = 0
        self._t_start_s = 0.0
        self.recorded = 0

    def record(
        self,
        t_s: float,
        reference: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
        measured: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    ) -> None:
        """Add the row of time ``t_s`` [s]: (position, velocity, force) of each side."""
        if self._rows == 0:
            self._t_start_s = t_s
        n = len(reference[0])
        row = self._rows
        for i in range(3):
            self._reference[row, i * n : (i + 1) * n] = reference[i]
            self._measured[row, i * n : (i + 1) * n] = measured[i]
        self._rows += 1
        self.recorded += 1
        if self._rows == self.batch_rows:
            self.flush()

    def flush(self) -> None:
        """Hand the rows so far to the queue (a copy), and start a new batch."""
        if self._rows == 0:
            return
        self.batches.put(
            SampleBatch(
                self.session_id,
                self._t_start_s,
                self.period_s,
                self.channels,
                self._reference[: self._rows].copy(),
                self._measured[: self._rows].copy(),
            )
        )
        self._rows = 0
