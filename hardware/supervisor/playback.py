"""Where along its set-point table the loop is, and the controlled stop along the path.

The reference is the table at a fractional row ``s`` that advances by ``rate`` rows per
cycle (1 while a motion runs). A controlled stop (category 2) lowers ``rate`` linearly to 0
over the reaction's ramp: the robot slows down *along its planned path* and holds the pose
where the path brought it, never a pose frozen off the path. Velocities are the table's
scaled by ``rate``; the feed-forward forces are the table's at ``s`` (at standstill: the
static load of the held pose, up to the dropped inertial part).
"""

from __future__ import annotations

import math

import numpy as np

from hardware.motion.setpoints import SetpointTable


class Playback:
    """The reference of each cycle from ``table``: :meth:`advance`, then read the buffers."""

    def __init__(self, table: SetpointTable) -> None:
        self.table = table
        self.s = 0.0
        self.rate = 0.0  # rows per cycle: 0 armed or holding, 1 running
        self._decrement = 0.0
        self.position = table.position[0].copy()
        self.velocity = np.zeros_like(self.position)
        self.force = table.force[0].copy()
        self._last = table.samples - 1

    @property
    def finished(self) -> bool:
        """Whether the last row has been reached."""
        return self.s >= self._last

    @property
    def standstill(self) -> bool:
        """Whether the reference no longer moves."""
        return self.rate == 0.0

    def soles_in_contact(self) -> tuple[str, ...]:
        """The soles on the floor at the current row (a hold mid-swing: the stance sole)."""
        return self.table.soles_in_contact(min(math.floor(self.s), self._last))

    def start(self) -> None:
        """Run the motion from the current row at full rate."""
        self.rate, self._decrement = 1.0, 0.0

    def ramp_down(self, ramp_s: float) -> None:
        """Slow the rate linearly to 0 over ``ramp_s`` [s] (0: stop at once)."""
        cycles = ramp_s * self.table.rate_hz
        if cycles < 1.0:
            self.rate = 0.0
        else:
            self._decrement = max(self._decrement, self.rate / cycles)

    def advance(self) -> None:
        """Move the reference by one cycle and fill position, velocity and force."""
        if self.rate > 0.0:
            self.s = min(self.s + self.rate, float(self._last))
            self.rate = max(self.rate - self._decrement, 0.0)
            if self.finished:
                self.rate = 0.0
        table = self.table
        j = min(math.floor(self.s), self._last - 1) if self._last > 0 else 0
        w = self.s - j
        if self._last == 0:
            w = 0.0
        k = min(j + 1, self._last)
        np.multiply(table.position[j], 1.0 - w, out=self.position)
        self.position += w * table.position[k]
        np.multiply(table.velocity[j], (1.0 - w) * self.rate, out=self.velocity)
        self.velocity += (w * self.rate) * table.velocity[k]
        np.multiply(table.force[j], 1.0 - w, out=self.force)
        self.force += w * table.force[k]
