"""Reference vs measured actuator positions of a session, reduced in one pass over its logs.

The tracking error of actuator ``j`` is ``e_j(t) = measured_j(t) - reference_j(t)`` [m or
rad] at every recorded row; RMS ``sqrt(mean(e_j^2))`` and max ``max |e_j|`` use every row,
the curves for the figures every ``stride``-th row (at most ``max_points`` per curve), with a
NaN row at each gap so that no line is drawn across missing time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.db.sessions import Database
from server.reports.channels import parse_channel
from server.reports.session_data import Gap, gap_between, iter_batches, log_extent

MAX_PLOT_POINTS = 2000


class InconsistentLog(ValueError):
    """A session's batches do not share one channel list."""

    def __init__(self, session_id: int, seq: int) -> None:
        super().__init__(
            f"session {session_id}: batch {seq} records other channels than the first batch"
        )
        self.session_id = session_id
        self.seq = seq


@dataclass(frozen=True)
class ActuatorTracking:
    """Tracking of one actuator: RMS and max |error| [unit], when the max occurred [s],
    and the measured range reached [unit]."""

    actuator: str
    group: str
    unit: str
    rms: float
    max: float
    max_at_s: float
    measured_min: float
    measured_max: float


@dataclass(frozen=True)
class Signals:
    """Positions for the figures (decimated, NaN rows at gaps) and the tracking per actuator;
    times on the session clock [s] (:mod:`server.reports.session_data`), ``end_s`` where the
    last row's cycle ended; ``path_end_s`` how far along the motion the reference got [s]
    (the stored motion time of the last batch plus its rows: one batch too far at most,
    when that batch was slowed down by a stop ramp)."""

    actuators: tuple[str, ...]
    time_s: NDArray[np.float64]
    reference: NDArray[np.float64]
    measured: NDArray[np.float64]
    tracking: tuple[ActuatorTracking, ...]
    gaps: tuple[Gap, ...]
    rows: int
    end_s: float
    path_end_s: float


class _Accumulator:
    """Sums over every row of the position channels ``columns``."""

    def __init__(self, width: int, stride: int) -> None:
        self.sum_sq = np.zeros(width)
        self.max_abs = np.full(width, -1.0)
        self.max_at = np.zeros(width)
        self.low = np.full(width, np.inf)
        self.high = np.full(width, -np.inf)
        self.rows = 0
        self.stride = stride
        self.plot_t: list[NDArray[np.float64]] = []
        self.plot_ref: list[NDArray[np.float64]] = []
        self.plot_meas: list[NDArray[np.float64]] = []

    def add(self, time_s: NDArray, reference: NDArray, measured: NDArray) -> None:
        error = measured.astype(float) - reference
        self.sum_sq += np.einsum("ij,ij->j", error, error)
        magnitude = np.abs(error)
        row = magnitude.argmax(axis=0)
        peak = magnitude[row, np.arange(magnitude.shape[1])]
        better = peak > self.max_abs
        self.max_abs[better] = peak[better]
        self.max_at[better] = time_s[row[better]]
        np.minimum(self.low, measured.min(axis=0), out=self.low)
        np.maximum(self.high, measured.max(axis=0), out=self.high)
        pick = (self.rows + np.arange(len(time_s))) % self.stride == 0
        self.plot_t.append(time_s[pick])
        self.plot_ref.append(reference[pick].astype(float))
        self.plot_meas.append(measured[pick].astype(float))
        self.rows += len(time_s)

    def break_line(self, gap: Gap, width: int) -> None:
        self.plot_t.append(np.array([gap.from_s]))
        self.plot_ref.append(np.full((1, width), np.nan))
        self.plot_meas.append(np.full((1, width), np.nan))


def read_signals(db: Database, session_id: int, max_points: int = MAX_PLOT_POINTS) -> Signals:
    """The session's position signals and tracking figures; every row read once, by pages."""
    extent = log_extent(db, session_id)
    positions = [i for i, name in enumerate(extent.channels) if name.endswith(".position")]
    names = tuple(extent.channels[i].removesuffix(".position") for i in positions)
    stride = max(1, math.ceil(extent.rows / max_points))
    acc = _Accumulator(len(positions), stride)
    gaps: list[Gap] = []
    previous = None
    path_end_s = 0.0
    for batch in iter_batches(db, session_id):
        if batch.channels != extent.channels:
            raise InconsistentLog(session_id, batch.seq)
        gap = gap_between(previous, batch)
        if gap is not None:
            gaps.append(gap)
            acc.break_line(gap, len(positions))
        acc.add(batch.time_s, batch.reference[:, positions], batch.measured[:, positions])
        path_end_s = max(path_end_s, batch.t_start_s + batch.period_s * len(batch.reference))
        previous = batch
    tracking = tuple(
        ActuatorTracking(
            name,
            parse_channel(f"{name}.position").group,
            parse_channel(f"{name}.position").unit,
            math.sqrt(acc.sum_sq[j] / acc.rows) if acc.rows else math.nan,
            float(acc.max_abs[j]) if acc.rows else math.nan,
            float(acc.max_at[j]),
            float(acc.low[j]),
            float(acc.high[j]),
        )
        for j, name in enumerate(names)
    )

    def stack(parts: list[NDArray]) -> NDArray:
        return np.concatenate(parts) if parts else np.zeros((0, len(names)))

    return Signals(
        names,
        np.concatenate(acc.plot_t) if acc.plot_t else np.zeros(0),
        stack(acc.plot_ref),
        stack(acc.plot_meas),
        tracking,
        tuple(gaps),
        acc.rows,
        previous.end_s if previous is not None else 0.0,
        path_end_s,
    )
