"""A supervisor loop on virtual time: the real engine, master and simulated robot.

Every cycle advances the clock by one period without sleeping; the frames are real frames
on python-can's virtual buses, so each safety reaction is measured in cycles and in [s].
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).parent.parent / "ocp"))  # the shared solved motions
sys.path.insert(0, str(Path(__file__).parent.parent / "server"))  # the service harness

from solved import exo, solved

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster
from hardware.canbus.settings import CanSettings
from hardware.motion import SetpointTable, build_setpoints
from hardware.sim.robot import SimulatedRobot
from hardware.supervisor.engine import Command, Engine
from hardware.supervisor.faults import FaultClass
from hardware.supervisor.lifecycle import Lifecycle, State
from hardware.supervisor.playback import Playback
from hardware.supervisor.settings import SupervisorSettings

RATE_HZ = 250.0
_PREFIXES = itertools.count()
_TABLES: dict[str, SetpointTable] = {}


def figure(name: str, measured: float, bound: float, unit: str = "s") -> None:
    """Print a safety reaction's measured figure beside its bound, in ms or mm for a value
    in [s] or [m] (at most the bound), or a count of frames (at least the bound); ``pytest -s``
    shows it, the closing notes quote it."""
    if unit == "frames":
        line = f"{measured:.0f} frames (at least {bound:.0f})"
    else:
        shown = {"s": "ms", "m": "mm"}[unit]
        line = f"{measured * 1e3:.1f} {shown} (at most {bound * 1e3:.1f} {shown})"
    print(f"\nsafety figure | {name} | {line}")


def table_of(kind: str) -> SetpointTable:
    """The default ``kind`` motion (fddp) as a set-point table at RATE_HZ, built once."""
    if kind not in _TABLES:
        _TABLES[kind] = build_setpoints(exo(), solved(kind), RATE_HZ)
    return _TABLES[kind]


class LoopRig:
    """An armed engine holding the start of ``kind``'s table on a brought-up robot."""

    def __init__(self, kind: str = "sit", settings: SupervisorSettings | None = None) -> None:
        prefix = f"sup{next(_PREFIXES)}-{time.monotonic_ns()}-"
        self.can = CanSettings.default().with_rate(RATE_HZ).with_channel_prefix(prefix)
        self.table = table_of(kind)
        self.robot = SimulatedRobot(self.can, self.table.position[0])
        self.master = CanMaster(self.can)
        with self.robot.serving():
            self.master.bring_up()
            self.master.enable()
        self.now = time.monotonic()
        self.exchange = self.master.start_cyclic(self.now)
        self.period = 1.0 / RATE_HZ
        self.reset(settings)

    def reset(self, settings: SupervisorSettings | None = None) -> None:
        """A new armed engine at the table's start: faults cleared, drives re-enabled
        through the cyclic controlwords, the simulated actuators placed at the start."""
        self.robot.faults.clear()
        self.robot.place(self.table.position[0])
        start = list(self.table.position[0])
        for controlword in cia402.RECOVERY_CONTROLWORDS:
            self.exchange.set_controlword(controlword)
            for _ in range(3):
                self.now += self.period
                self.exchange.send(start, [0.0] * len(start), self.now)
                self.robot.poll(self.now)
                self.exchange.receive(self.now)
        self.robot.place(self.table.position[0])
        self.events: list[dict[str, Any]] = []
        self.lifecycle = Lifecycle(State.ARMED)
        self.engine = Engine(
            self.exchange,
            Playback(self.table),
            self.lifecycle,
            settings or SupervisorSettings(),
            self.events.append,
            self.robot.poll,
            plant=self._set_load,
        )
        self.engine.session_id = 1
        self.cycle(10)  # settle on the start pose
        assert self.engine.faults == [], self.engine.faults

    def _set_load(self, playback: Playback) -> None:
        self.robot.set_loads(playback.force * self.engine.settings.sim_load_scale)

    def cycle(self, n: int = 1) -> None:
        """Run ``n`` cycles of virtual time."""
        for _ in range(n):
            self.now += self.period
            self.engine.cycle(self.now)

    def start(self) -> None:
        """Start the motion with a fresh console heartbeat."""
        self.engine.console_deadline_s = self.now + 1e9
        self.engine.request(Command("start", None, "tester", self.now))
        self.cycle()
        assert self.lifecycle.state is State.ACTIVE

    def run_until(self, predicate, max_s: float) -> float:
        """Cycle until ``predicate()``; the virtual time it took [s] (fails past max_s)."""
        start = self.now
        while not predicate():
            assert self.now - start < max_s, f"not within {max_s} s: {self.lifecycle.state}"
            self.cycle()
        return self.now - start

    def faults(self, code: FaultClass) -> list:
        return [f for f in self.engine.faults if f.code is code]

    def kinds(self) -> list[str]:
        return [e["kind"] for e in self.events]

    def close(self) -> None:
        self.master.close()
        self.robot.close()


@pytest.fixture(scope="module")
def shared_rig() -> Iterator[LoopRig]:
    """One brought-up robot per module (bring-up takes seconds)."""
    rig = LoopRig()
    yield rig
    rig.close()


@pytest.fixture
def rig(shared_rig: LoopRig) -> LoopRig:
    """The module's robot with a fresh armed engine at the start of the sit."""
    shared_rig.reset()
    return shared_rig
