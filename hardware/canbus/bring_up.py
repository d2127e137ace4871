"""The master's bring-up of the drives, through ``canopen``: NMT, heartbeats, SDO, CiA 402.

:class:`CanMaster` owns one python-can bus and one ``canopen.Network`` per bus, a
``canopen.BaseNode402`` per drive. Bring-up runs canopen's listener threads (SDO transfers
block until the answer arrives); :meth:`CanMaster.start_cyclic` stops them and hands the
buses to a single-threaded :class:`CyclicExchange`; :meth:`CanMaster.stop_cyclic` gives
them back for SDO work (fault reset, reconfiguration).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import can
import canopen
from canopen.nmt import NmtError
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from hardware.canbus import cia402
from hardware.canbus.cyclic import CyclicExchange
from hardware.canbus.dictionary import (
    ABORT_CONNECTION_OPTION,
    ABORT_QUICK_STOP,
    COUNTER_SUBINDEX,
    CRC_SUBINDEX,
    CSP_MODE,
    FOLLOWING_ERROR_WINDOW,
    INTEGRITY_SETTINGS,
    INTERPOLATION_PERIOD,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    POSITION_ACTUAL,
    PRODUCER_HEARTBEAT_MS,
    RECEIVE_INTEGRITY,
    RPDO_TIMEOUT_MS,
    STATUSWORD,
    SYNC_COUNTER_OVERFLOW,
    SYNC_PERIOD_US,
    TRANSMIT_INTEGRITY,
    interpolation_period,
    load_dictionary,
)
from hardware.canbus.pdo_layout import PDO_NUMBERS
from hardware.canbus.recorder import BlfRecorder
from hardware.canbus.scaling import axis_scaling
from hardware.canbus.settings import CanSettings
from hardware.canbus.transport import open_bus
from hardware.errors import BringUpFailed
from solver.model.limits import actuators

FOLLOWING_ERROR_WINDOW_SI = {"m": 0.005, "rad": 0.05}  # 0x6065 written at bring-up: m, rad
# canopen waits 0.3 s for an SDO answer; the simulated drives answer from a thread that a
# loaded 2-core machine may not schedule that soon. Real drives answer within milliseconds:
# the longer wait only delays the report of a drive that does not answer at all.
SDO_RESPONSE_TIMEOUT_S = 2.0
LISTENER_TIMEOUT_S = 0.01  # canopen listener threads wake this often (stops are this quick)
SYNCHRONOUS = 1  # PDO transmission type: every SYNC
CAN_FD_MAX_PDO_BITS = 64 * 8  # a CAN FD frame carries up to 64 bytes


class _FdPdoSizeFilter(logging.Filter):
    """Drops canopen's "Max size of PDO exceeded (N > 64)" for PDOs that fit a CAN FD frame.

    canopen checks every PDO mapping against the classic-CAN 8 bytes (64 bits) and warns
    for each variable added beyond it, so reading our CAN FD mappings (12 and 16 bytes)
    logged six lines per drive. That check is wrong for CAN FD; the classic limit is ours
    to enforce and is: ``pdo_layout.read_layouts`` refuses a mapping over 8 bytes on a
    classic bus with a MappingError. A mapping beyond 64 bytes still warns.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        if record.msg == "Max size of PDO exceeded (%d > 64)" and record.args:
            return record.args[0] > CAN_FD_MAX_PDO_BITS
        return True


logging.getLogger("canopen.pdo.base").addFilter(_FdPdoSizeFilter())


class _Node402(canopen.BaseNode402):
    """canopen's CiA 402 node, its statusword read by SDO without a warning per read.

    At bring-up no PDO runs yet (the drives send TPDOs on SYNC, which starts with the
    cyclic exchange), so the statusword can only come by SDO. canopen's ``BaseNode402``
    reads it by SDO too, but first looks for it in TPDOs we never set up for it and logs
    "The object 0x6041 is not a configured TPDO, fallback to SDO" on every read: hundreds
    of lines per bring-up, since each state change polls the statusword.
    """

    @property
    def statusword(self) -> int:
        """0x6041, read by SDO now."""
        return self.sdo[STATUSWORD].raw


@dataclass(frozen=True)
class DriveReport:
    """What bring-up read from a drive: CiA 402 state, statusword, position [m or rad]."""

    name: str
    node_id: int
    state: str
    statusword: int
    position: float


class CanMaster:
    """Master side of every bus of ``settings``; ``buses`` are opened from the settings
    (python-can) unless given, in layout order."""

    def __init__(self, settings: CanSettings, buses: Sequence[can.BusABC] | None = None) -> None:
        self.settings = settings
        self._owns_buses = buses is None
        self.buses = list(buses) if buses is not None else [open_bus(b) for b in settings.buses]
        self.networks = [canopen.Network(bus) for bus in self.buses]
        specs = {spec.name: (i, spec) for i, spec in enumerate(actuators())}
        self.nodes: dict[str, _Node402] = {}
        self._scaling = {}
        for network, bus_settings in zip(self.networks, settings.buses, strict=True):
            for name in bus_settings.drives:
                index, spec = specs[name]
                node = _Node402(index + 1, load_dictionary(index + 1))
                node.sdo.RESPONSE_TIMEOUT = SDO_RESPONSE_TIMEOUT_S
                network.add_node(node)
                self.nodes[name] = node
                self._scaling[name] = axis_scaling(spec)
        self._protocol = {d: b.protocol for b in settings.buses for d in b.drives}
        self.cyclic: CyclicExchange | None = None
        self._listen()

    def _listen(self) -> None:
        for network, bus in zip(self.networks, self.buses, strict=True):
            network.notifier = can.Notifier(bus, network.listeners, LISTENER_TIMEOUT_S)

    def _stop_listening(self) -> None:
        for network in self.networks:
            if network.notifier is not None:
                network.notifier.stop()
                network.notifier = None

    def _step(self, name: str, step: str, action: object) -> object:
        try:
            return action() if callable(action) else action
        except (SdoAbortedError, SdoCommunicationError, NmtError, RuntimeError, ValueError) as e:
            raise BringUpFailed(name, step, str(e)) from e

    def bring_up(self, timeout_s: float = 2.0) -> list[DriveReport]:
        """NMT pre-operational, find every drive by its heartbeat, configure it by SDO
        (heartbeat, SYNC period and counter, 0x60C2, 0x6007 and its timeout, integrity,
        following-error window, CSP, the PDO mapping of its bus), read its state and
        position, then NMT operational. Raises :class:`BringUpFailed` naming the drive."""
        if self.cyclic is not None:
            raise BringUpFailed("*", "bring-up", "stop the cyclic exchange first")
        for network in self.networks:
            network.nmt.state = "PRE-OPERATIONAL"
        for name, node in self.nodes.items():
            self._step(name, "heartbeat", lambda n=node: n.nmt.wait_for_heartbeat(timeout_s))
        reports = []
        for name, node in self.nodes.items():
            self._step(name, "configuration", lambda n=node, d=name: self._configure(d, n))
            reports.append(self._step(name, "state", lambda n=node, d=name: self._report(d, n)))
        for network in self.networks:
            network.nmt.state = "OPERATIONAL"
        return reports

    def _configure(self, name: str, node: _Node402) -> None:
        settings, scaling = self.settings, self._scaling[name]
        sdo = node.sdo
        sdo[PRODUCER_HEARTBEAT_MS].raw = settings.heartbeat_producer_ms
        sdo[SYNC_COUNTER_OVERFLOW].raw = settings.sync_counter_overflow
        sdo[SYNC_PERIOD_US].raw = round(settings.period_s * 1e6)
        value, index = interpolation_period(settings.period_s)
        sdo[INTERPOLATION_PERIOD][1].raw = value
        sdo[INTERPOLATION_PERIOD][2].raw = index
        sdo[ABORT_CONNECTION_OPTION].raw = ABORT_QUICK_STOP
        sdo[RPDO_TIMEOUT_MS].raw = settings.rpdo_timeout_ms
        if settings.integrity:
            sdo[INTEGRITY_SETTINGS][1].raw = 1
            sdo[INTEGRITY_SETTINGS][2].raw = settings.max_counter_delta
        elif INTEGRITY_SETTINGS in node.object_dictionary:
            sdo[INTEGRITY_SETTINGS][1].raw = 0
        window = FOLLOWING_ERROR_WINDOW_SI[scaling.unit] * scaling.counts_per_unit
        sdo[FOLLOWING_ERROR_WINDOW].raw = round(window)
        # 0x6060 by SDO and checked in 0x6061: canopen's op_mode setter logs and swallows a
        # failure, and its getter warns on every read when 0x6061 is in no TPDO
        if not node.is_op_mode_supported("CYCLIC SYNCHRONOUS POSITION"):
            raise BringUpFailed(name, "configuration", "0x6502 does not list CSP")
        sdo[MODES_OF_OPERATION].raw = CSP_MODE
        mode = sdo[MODES_OF_OPERATION_DISPLAY].raw
        if mode != CSP_MODE:
            raise BringUpFailed(name, "configuration", f"mode of operation {mode}, not CSP (8)")
        used = PDO_NUMBERS[self._protocol[name]]
        for pdos, guard in ((node.rpdo, RECEIVE_INTEGRITY), (node.tpdo, TRANSMIT_INTEGRITY)):
            pdos.read(from_od=True)
            for number, pdo in pdos.map.items():
                pdo.enabled = number in used
                pdo.trans_type = SYNCHRONOUS
                if not settings.integrity:
                    dropped = ((guard, COUNTER_SUBINDEX), (guard, CRC_SUBINDEX))
                    kept = [
                        (v.index, v.subindex)
                        for v in pdo.map
                        if (v.index, v.subindex) not in dropped
                    ]
                    pdo.clear()
                    for index, subindex in kept:
                        pdo.add_variable(index, subindex)
            pdos.save()

    def _report(self, name: str, node: _Node402) -> DriveReport:
        word = node.sdo[STATUSWORD].raw
        counts = node.sdo[POSITION_ACTUAL].raw
        position = counts / self._scaling[name].counts_per_unit
        return DriveReport(name, node.id, cia402.state_of(word), word, position)

    def _each(self, drive: str | None, step: str, target: str) -> None:
        for name, node in self.nodes.items():
            if drive is None or name == drive:
                self._step(name, step, lambda n=node, t=target: setattr(n, "state", t))

    def enable(self, drive: str | None = None) -> None:
        """CiA 402 to OPERATION ENABLED (through ready and switched on), by SDO."""
        self._each(drive, "enable", cia402.OPERATION_ENABLED)

    def disable(self, drive: str | None = None) -> None:
        """CiA 402 to SWITCH ON DISABLED (power off), by SDO."""
        self._each(drive, "disable", cia402.SWITCH_ON_DISABLED)

    def quick_stop(self, drive: str | None = None) -> None:
        """CiA 402 quick stop (OPERATION ENABLED -> QUICK STOP ACTIVE), by SDO."""
        self._each(drive, "quick stop", cia402.QUICK_STOP_ACTIVE)

    def fault_reset(self, drive: str | None = None) -> None:
        """Fault reset (a rising edge of controlword bit 7): FAULT -> SWITCH ON DISABLED."""
        for name, node in self.nodes.items():
            if (drive is None or name == drive) and node.is_faulted():
                self._step(name, "fault reset", lambda n=node: setattr(n, "controlword", 0))
                self._each(name, "fault reset", cia402.SWITCH_ON_DISABLED)

    def states(self) -> dict[str, str]:
        """The CiA 402 state of every drive, read by SDO."""
        return {name: cia402.state_of(n.sdo[STATUSWORD].raw) for name, n in self.nodes.items()}

    def start_cyclic(self, now_s: float, recorder: BlfRecorder | None = None) -> CyclicExchange:
        """Stop canopen's listeners and return the single-threaded cyclic exchange."""
        self._stop_listening()
        self.cyclic = CyclicExchange(self.settings, self.buses, now_s, recorder)
        return self.cyclic

    def stop_cyclic(self) -> None:
        """End the cyclic exchange; canopen listens again (SDO, NMT, EMCY)."""
        self.cyclic = None
        self._listen()

    def close(self) -> None:
        """Stop listening and shut down the buses this master opened."""
        self._stop_listening()
        if self._owns_buses:
            for bus in self.buses:
                bus.shutdown()
