"""Faults the simulated robot can be told to produce, switchable at run time.

Frame faults act on what a drive transmits (its status PDOs, heartbeats) or on a whole bus
(all frames both ways, error frames); behaviour faults act on the drive itself (EMCY, lag,
saturation, fault state). Every one is visible to a receiver on the bus as a typed link
fault of ``hardware.errors`` (tests/hardware/test_fault_injection.py shows which).
Durations are in [s] of the poll clock (the ``now_s`` the robot is polled with).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from hardware.canbus.transport import CAN_ERR_BUSOFF, CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE
from hardware.sim.drive import SimulatedDrive


@dataclass
class DriveFaults:
    """Pending frame faults of one drive (counts are frames, times in [s])."""

    drop_frames: int = 0
    corrupt_frames: int = 0
    corrupt_byte: int = 0
    repeat_counter_frames: int = 0
    reorder_pending: bool = False
    delay_s: float = 0.0
    heartbeat_silent: bool = False


@dataclass
class BusFaults:
    """Faults of one bus: silence (all frames both ways) until a time, bus-off."""

    silent_for_s: float = 0.0
    silent_until_s: float = -1.0
    bus_off: bool = False
    error_frames: list[tuple[int, int]] = field(default_factory=list)  # (class id, status)


class FaultInjector:
    """The switchboard of the simulated robot's faults (``robot.faults``)."""

    def __init__(self, drives: Sequence[SimulatedDrive], bus_names: Sequence[str]) -> None:
        self._drives = {d.name: d for d in drives}
        self.drives: dict[str, DriveFaults] = {d.name: DriveFaults() for d in drives}
        self.buses: dict[str, BusFaults] = {name: BusFaults() for name in bus_names}

    def drop(self, drive: str, frames: int = 1) -> None:
        """Drop the next ``frames`` status frames of a drive (one, or a burst)."""
        self.drives[drive].drop_frames += frames

    def drop_all(self, duration_s: float, bus: str | None = None) -> None:
        """Drop every frame both ways on a bus (all buses if None) for ``duration_s``,
        starting at the next poll."""
        for name in [bus] if bus else list(self.buses):
            self.buses[name].silent_for_s = duration_s

    def delay(self, drive: str, delay_s: float) -> None:
        """Hold each status frame of a drive back by ``delay_s`` (0 to stop)."""
        self.drives[drive].delay_s = delay_s

    def corrupt(self, drive: str, byte: int = 0, frames: int = 1) -> None:
        """Flip every bit of ``byte`` in the next ``frames`` status frames (after the CRC)."""
        self.drives[drive].corrupt_frames += frames
        self.drives[drive].corrupt_byte = byte

    def repeat_counter(self, drive: str, frames: int = 1) -> None:
        """The next ``frames`` status frames repeat the previous counter (valid CRC)."""
        self.drives[drive].repeat_counter_frames += frames

    def reorder(self, drive: str) -> None:
        """Swap the next two status frames of a drive: hold one back, send it after the next."""
        self.drives[drive].reorder_pending = True

    def silence_heartbeat(self, drive: str, silent: bool = True) -> None:
        """Stop (or resume) a drive's heartbeat."""
        self.drives[drive].heartbeat_silent = silent

    def emergency(self, drive: str, code: int = 0x2310, register: int = 0x02) -> None:
        """Make a drive send an EMCY now (default: continuous over-current, current error)."""
        self._drives[drive].node.emcy.send(code, register)

    def lag(self, drive: str, gain_scale: float) -> None:
        """Scale a drive's position-loop bandwidth (e.g. 0.05: it lags, following error)."""
        self._drives[drive].plant.gain_scale = gain_scale

    def saturate(self, drive: str, force_scale: float) -> None:
        """Scale a drive's force limit (e.g. 0.01: it saturates, internal limit active)."""
        self._drives[drive].plant.force_scale = force_scale

    def fault(self, drive: str, code: int = 0x5530) -> None:
        """Put a drive into FAULT with EMCY ``code`` (default: hardware memory error)."""
        self._drives[drive].enter_fault(code)

    def error_passive(self, bus: str) -> None:
        """Report the bus's controllers error-passive (a SocketCAN-style error frame)."""
        self.buses[bus].error_frames.append((CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE))

    def bus_off(self, bus: str) -> None:
        """Take the drives of a bus off the bus: an error frame, then silence both ways."""
        self.buses[bus].error_frames.append((CAN_ERR_BUSOFF, 0))
        self.buses[bus].bus_off = True

    def clear(self) -> None:
        """Undo every fault that is not a drive state (faulted drives need a fault reset)."""
        for faults in self.drives.values():
            faults.__init__()
        for faults in self.buses.values():
            faults.__init__()
        for drive in self._drives.values():
            drive.plant.gain_scale = drive.plant.force_scale = 1.0
