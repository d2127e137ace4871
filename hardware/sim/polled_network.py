"""A ``canopen.Network`` for simulated drives that sends through the simulated bus and
keeps its periodic messages (the heartbeat producer of ``canopen.LocalNode``) on the poll
turn instead of one python-can thread each."""

from __future__ import annotations

import math
from collections.abc import Callable

import canopen


class PolledPeriodicTask:
    """A periodic message sent from ``service(now_s)``; the interface canopen's NMT slave
    uses (``update``, ``stop``)."""

    def __init__(self, can_id: int, data: bytes, period_s: float) -> None:
        self.can_id = can_id
        self.data = bytes(data)
        self.period_s = period_s
        self.next_s: float | None = None
        self.stopped = False

    def update(self, data: bytes) -> None:
        """New payload from the next transmission on."""
        self.data = bytes(data)

    def stop(self) -> None:
        """Stop transmitting."""
        self.stopped = True

    def due(self, now_s: float) -> bool:
        """Whether a transmission is due at ``now_s``; advances the schedule if so."""
        if self.next_s is None:
            self.next_s = now_s
        if now_s < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s < now_s:
            self.next_s = now_s + self.period_s
        return True


class PolledNetwork(canopen.Network):
    """canopen network of one simulated bus: ``send(can_id, data)`` transmits, periodic
    tasks are collected in :attr:`tasks` for the bus's poll turn."""

    def __init__(self, send: Callable[[int, bytes], None]) -> None:
        super().__init__(None)
        self._send = send
        self.tasks: list[PolledPeriodicTask] = []
        self.next_due_s = -math.inf  # no task is due before this time [s] (read by the poll)

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        """Send through the simulated bus (its fault injection applies)."""
        del remote  # no remote frames in our profile
        self._send(can_id, bytes(data))

    def send_periodic(
        self, can_id: int, data: bytes, period: float, remote: bool = False
    ) -> PolledPeriodicTask:
        """Register a periodic message serviced by the poll turn."""
        del remote
        task = PolledPeriodicTask(can_id, data, period)
        self.tasks.append(task)
        self.next_due_s = -math.inf  # a new task is due at once
        return task

    def due_tasks(self, now_s: float) -> list[PolledPeriodicTask]:
        """The tasks due at ``now_s``, their schedules advanced; stopped tasks are dropped.
        Cheap when none is due (one comparison: heartbeats are every 20 ms or so)."""
        if now_s < self.next_due_s:
            return []
        self.tasks = [task for task in self.tasks if not task.stopped]
        due = [task for task in self.tasks if task.due(now_s)]
        self.next_due_s = min((task.next_s for task in self.tasks), default=math.inf)
        return due
