"""Shared rigs: the simulated robot and the master on python-can virtual buses."""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster
from hardware.canbus.settings import CanSettings
from hardware.errors import LinkFault
from hardware.sim.robot import SimulatedRobot

sys.path.insert(0, str(Path(__file__).parent.parent / "ocp"))  # the shared solved motions

_PREFIXES = itertools.count()


class Rig:
    """A brought-up, enabled robot with the master in cyclic mode, on virtual time.

    Every cycle advances the shared clock by one period without sleeping: the drives and the
    master both run on the ``now_s`` the loop passes (the frames are real frames).
    """

    def __init__(
        self, settings: CanSettings | None = None, start_positions: Sequence[float] | None = None
    ) -> None:
        prefix = f"test{next(_PREFIXES)}-{time.monotonic_ns()}-"
        self.settings = (settings or CanSettings.default()).with_channel_prefix(prefix)
        self.robot = SimulatedRobot(self.settings, start_positions)
        self.master = CanMaster(self.settings)
        with self.robot.serving():
            reports = self.master.bring_up()
            self.master.enable()
        by_name = {r.name: r.position for r in reports}
        self.start = [by_name[name] for name in self.settings.drive_names]
        self.now = time.monotonic()
        self.exchange = self.master.start_cyclic(self.now)
        self.names = self.exchange.names

    def measured(self) -> list[float]:
        """The positions the drives last reported [m, rad]."""
        return list(self.exchange.status.position)

    def cycle(
        self,
        n: int = 1,
        positions: Sequence[float] | None = None,
        forces: Sequence[float] | None = None,
        send: bool = True,
    ) -> list[list[LinkFault]]:
        """Run ``n`` cycles (send, the robot's turn, receive); the faults of each."""
        positions = self.start if positions is None else positions
        forces = [0.0] * len(self.names) if forces is None else forces
        out = []
        for _ in range(n):
            self.now += self.settings.period_s
            if send:
                self.exchange.send(positions, forces, self.now)
            self.robot.poll(self.now)
            out.append(self.exchange.receive(self.now) if send else [])
        return out

    def recover(self) -> None:
        """Clear the injected faults and bring every drive back to OPERATION ENABLED through
        the controlword of the cyclic frames (disable, fault reset, shutdown, on, enable)."""
        self.robot.faults.clear()
        for controlword in cia402.RECOVERY_CONTROLWORDS:
            self.exchange.set_controlword(controlword)
            self.cycle(3, positions=self.measured())
        self.start = self.measured()
        self.cycle(60)

    def close(self) -> None:
        self.master.close()
        self.robot.close()


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    """One brought-up default layout (6 FD buses, 20 drives) per test module."""
    rig = Rig()
    rig.cycle(5)
    yield rig
    rig.close()


def faults_of(cycles: list[list[LinkFault]], kind: type, drive: str | None = None) -> list:
    """Every fault of ``kind`` (for ``drive`` if given), in cycle order."""
    return [
        f
        for faults in cycles
        for f in faults
        if isinstance(f, kind) and (drive is None or f.drive == drive)
    ]
