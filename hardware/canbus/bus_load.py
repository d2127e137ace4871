"""Bus load of a layout: worst-case frame lengths and the share of each bus a cycle takes.

Classic frame, 11-bit ID, ``n`` data bytes, worst-case bit stuffing (Davis et al. 2007,
"Controller Area Network (CAN) schedulability analysis"), including the 3-bit interframe
space: ``bits = 34 + 8 n + 13 + floor((34 + 8 n - 1) / 4)`` -> 135 bits for n = 8, 135 us at
1 Mbit/s.

CAN FD frame, 11-bit ID, bit-rate switching (ISO 11898-1:2015): at the nominal rate the 17
bits SOF..BRS with worst-case stuffing (+4) and the 12 bits ACK, delimiter, EOF and IFS; at
the data rate ESI, DLC and data (5 + 8 n bits, dynamic stuffing ``floor((4 + 8 n) / 4)``),
the stuff count and CRC (4 + 17 bits up to 16 data bytes, 4 + 21 above) with their fixed
stuff bits (one per 4 bits, rounded up) and the CRC delimiter -> 33 + 114 bits for n = 8,
55.8 us at 1 / 5 Mbit/s.

A cycle on a bus is: one SYNC (classic, 1 byte with the SYNC counter, 0 without), then per
drive its command and status frames (the PDO mapping decides how many and how long), plus
each drive's heartbeat (1 byte) at its producer period. Sporadic traffic (SDO, EMCY) is not
budgeted: it only flows at bring-up or after a fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from hardware.canbus.dictionary import load_dictionary
from hardware.canbus.pdo_layout import read_layouts
from hardware.canbus.settings import BusSettings, CanSettings
from hardware.errors import BusOverloaded

LOAD_LIMIT = 0.70  # share of a bus's bit time the cyclic traffic may use


def classic_frame_bits(data_bytes: int) -> int:
    """Worst-case bits of a classic frame with an 11-bit ID (interframe space included)."""
    payload = 8 * data_bytes
    return 34 + payload + 13 + (34 + payload - 1) // 4


def fd_frame_bits(data_bytes: int) -> tuple[int, int]:
    """Worst-case (nominal-rate bits, data-rate bits) of a CAN FD frame with BRS, 11-bit ID."""
    arbitration = 17 + (17 - 1) // 4
    tail = 1 + 1 + 7 + 3
    payload = 5 + 8 * data_bytes
    crc = 17 if data_bytes <= 16 else 21
    data_phase = payload + (payload - 1) // 4 + 4 + crc + -(-(4 + crc) // 4) + 1
    return arbitration + tail, data_phase


def frame_time_s(
    protocol: str, data_bytes: int, nominal_bitrate: int, data_bitrate: int | None
) -> float:
    """Worst-case duration of one frame in [s] (``protocol`` 'classic' or 'fd')."""
    if protocol == "classic":
        return classic_frame_bits(data_bytes) / nominal_bitrate
    nominal_bits, data_bits = fd_frame_bits(data_bytes)
    return nominal_bits / nominal_bitrate + data_bits / (data_bitrate or nominal_bitrate)


@dataclass(frozen=True)
class BusBudget:
    """The cyclic traffic of one bus: frames per cycle, their data lengths in bytes (SYNC
    first), bus time per cycle in [s], heartbeat time per second in [s], and the load (0-1)
    at ``rate_hz``."""

    bus: BusSettings
    rate_hz: float
    payload_bytes: tuple[int, ...]
    cycle_time_s: float
    heartbeat_time_per_s: float
    load: float

    @property
    def frames_per_cycle(self) -> int:
        """Frames one cycle puts on the bus (heartbeats excluded)."""
        return len(self.payload_bytes)

    @property
    def max_rate_hz(self) -> float:
        """Highest cycle rate in [Hz] at which this bus stays within :data:`LOAD_LIMIT`."""
        return (LOAD_LIMIT - self.heartbeat_time_per_s) / self.cycle_time_s


@cache
def _frame_lengths(protocol: str, integrity: bool) -> tuple[tuple[int, ...], tuple[int, ...]]:
    od = load_dictionary(1)
    rx = tuple(p.frame_length for p in read_layouts(od, "rx", protocol, integrity))
    tx = tuple(p.frame_length for p in read_layouts(od, "tx", protocol, integrity))
    return rx, tx


def bus_budget(bus: BusSettings, settings: CanSettings) -> BusBudget:
    """The budget of one bus of ``settings`` at its rate."""
    rx, tx = _frame_lengths(bus.protocol, settings.integrity)
    sync = 1 if settings.sync_counter_overflow else 0
    pdo_frames = tuple(length for _ in bus.drives for length in rx + tx)
    time = classic_frame_bits(sync) / bus.nominal_bitrate + sum(
        frame_time_s(bus.protocol, n, bus.nominal_bitrate, bus.data_bitrate) for n in pdo_frames
    )
    heartbeat = (
        len(bus.drives)
        * (1000.0 / settings.heartbeat_producer_ms)
        * classic_frame_bits(1)
        / bus.nominal_bitrate
    )
    return BusBudget(
        bus=bus,
        rate_hz=settings.rate_hz,
        payload_bytes=(sync, *pdo_frames),
        cycle_time_s=time,
        heartbeat_time_per_s=heartbeat,
        load=time * settings.rate_hz + heartbeat,
    )


def layout_budget(settings: CanSettings) -> tuple[BusBudget, ...]:
    """The budget of every bus, in layout order."""
    return tuple(bus_budget(bus, settings) for bus in settings.buses)


def check_budget(settings: CanSettings) -> tuple[BusBudget, ...]:
    """:func:`layout_budget`, refused with :class:`BusOverloaded` (the most loaded bus) if a
    bus exceeds :data:`LOAD_LIMIT`."""
    budgets = layout_budget(settings)
    worst = max(budgets, key=lambda b: b.load)
    if worst.load > LOAD_LIMIT:
        raise BusOverloaded(worst.bus.name, worst.load, LOAD_LIMIT, settings.rate_hz)
    return budgets
