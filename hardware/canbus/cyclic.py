"""The cyclic exchange of the master: SYNC and every command out, every status in, checked.

One cycle is ``send(positions, forces, now_s)`` then (after the drives had their turn: on
hardware they run by themselves, the simulated robot is polled) ``receive(now_s)``. Each
received frame is checked for its expected COB-ID and length, its CRC and counter (integrity
profile), and each drive's statusword for the state the controlword asks for, following
error and internal limit; EMCY, heartbeats (consumer timeouts) and error frames / bus state
are watched on the same pass. Every finding is a typed :class:`hardware.errors.LinkFault`,
returned with the cycle and counted in :attr:`CyclicExchange.counts` (per type) and
:attr:`CyclicExchange.drive_counts` (per drive and type). Nothing is raised for a link
fault; a value that does not fit its PDO field raises :class:`ValueOutOfRange` before any
frame of the cycle leaves.

Codecs and frames are built once; the loop reuses them (no allocation per frame beyond
the struct argument tuples and the payload ``bytes``). The frames are
:class:`hardware.canbus.frame.Frame`s: cheap to deep-copy on python-can's virtual bus.
"""

from __future__ import annotations

import struct
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import can
import numpy as np

from hardware.canbus import cia402
from hardware.canbus.codec import (
    COMMAND_OBJECTS,
    INT16_MAX,
    INT16_MIN,
    INT32_MAX,
    INT32_MIN,
    STATUS_OBJECTS,
    PdoCodec,
    force_units,
    position_counts,
)
from hardware.canbus.dictionary import EMCY_BASE, HEARTBEAT_BASE, SYNC_COB_ID, load_dictionary
from hardware.canbus.frame import Frame
from hardware.canbus.heartbeat import HeartbeatMonitor
from hardware.canbus.pdo_layout import read_layouts
from hardware.canbus.recorder import BlfRecorder
from hardware.canbus.scaling import axis_scaling
from hardware.canbus.settings import BusSettings, CanSettings
from hardware.canbus.transport import (
    CAN_ERR_BUSOFF,
    CAN_ERR_CRTL,
    CAN_ERR_CRTL_RX_PASSIVE,
    CAN_ERR_CRTL_TX_PASSIVE,
)
from hardware.errors import (
    BusErrorPassive,
    BusOff,
    CounterError,
    CrcMismatch,
    DriveStateMismatch,
    EmergencyReceived,
    FollowingErrorReported,
    InternalLimitActive,
    LateFrame,
    LinkFault,
    MissingFrame,
    SendFailed,
    UnexpectedFrame,
    WrongLength,
)
from solver.model.limits import actuators

BUS_STATE_POLL_CYCLES = 100  # read python-can's bus state every this many cycles
_EMCY = struct.Struct("<HB5s")
_SYNC_PAYLOADS = tuple(bytes((counter,)) for counter in range(256))


@dataclass
class DriveStatus:
    """The latest decoded status of every drive (Table I order): position [m, rad],
    velocity [m/s, rad/s], force [N, Nm], statusword, and whether it arrived this cycle."""

    position: list[float]
    velocity: list[float]
    force: list[float]
    statusword: list[int]
    received: list[bool]


class _TxSlot:
    __slots__ = ("buffer", "codec", "counter", "crc_offset", "crc_start", "drive", "message")
    __slots__ += ("pack_into", "seal", "whole")

    def __init__(self, codec: PdoCodec, drive: int, fd: bool) -> None:
        self.codec = codec
        self.drive = drive
        self.counter = 0
        # the codec's parts, for the inline encode of a PDO that carries the whole command
        # with integrity (CAN FD): codec.encode without its call and pick
        self.whole = codec.integrity and codec.pick == tuple(range(len(COMMAND_OBJECTS)))
        self.pack_into, self.buffer, self.seal = codec.pack_into, codec.buffer, codec.seal
        self.crc_start, self.crc_offset = codec.crc_start, codec.crc_offset
        self.message = Frame(
            arbitration_id=codec.cob_id,
            is_extended_id=False,
            data=bytes(codec.length),
            is_fd=fd,
            bitrate_switch=fd,
        )


class _RxSlot:
    __slots__ = ("codec", "counter", "crc8", "crc_offset", "crc_start", "decode", "drive")
    __slots__ += ("first", "integrity", "length", "n", "name", "pick", "seen", "stop")

    def __init__(self, codec: PdoCodec, drive: int, name: str) -> None:
        self.codec = codec
        self.drive = drive
        self.name = name
        self.length = codec.length
        self.counter: int | None = None
        self.seen = -1
        # the codec's parts, for the inline decode and checks of _accept
        self.decode, self.integrity = codec.decode, codec.integrity
        self.crc8, self.crc_start, self.crc_offset = codec.crc8, codec.crc_start, codec.crc_offset
        self.pick, self.first, self.stop = codec.pick, codec.first, codec.stop
        self.n = len(codec.pick)


class _BusIo:
    __slots__ = ("bus", "frames", "index", "name", "rx", "sync", "tx")

    def __init__(self, index: int, settings: BusSettings, bus: can.BusABC, sync_bytes: int) -> None:
        self.index = index
        self.name = settings.name
        self.bus = bus
        self.sync = Frame(arbitration_id=SYNC_COB_ID, is_extended_id=False, data=bytes(sync_bytes))
        self.tx: list[_TxSlot] = []
        self.rx: dict[int, _RxSlot] = {}
        self.frames: list[Frame] = [self.sync]  # one cycle's frames in sending order


class CyclicExchange:
    """SYNC + commands out, status in, with per-frame checks (see the module docstring).

    ``buses`` are the open python-can buses in layout order; ``now_s`` the loop clock at
    start [s] (heartbeat supervision starts then); ``recorder`` optionally records every
    frame sent and received.
    """

    def __init__(
        self,
        settings: CanSettings,
        buses: Sequence[can.BusABC],
        now_s: float,
        recorder: BlfRecorder | None = None,
    ) -> None:
        specs = {spec.name: (i, spec) for i, spec in enumerate(actuators())}
        self.settings = settings
        self.names = settings.drive_names
        n = len(self.names)
        self.scalings = [axis_scaling(specs[name][1]) for name in self.names]
        self._cpu = [s.counts_per_unit for s in self.scalings]
        self._fpu = [s.force_per_unit for s in self.scalings]
        self.integrity = settings.integrity
        self.max_delta = settings.max_counter_delta
        self._expected = [cia402.OPERATION_ENABLED] * n
        self.status = DriveStatus([0.0] * n, [0.0] * n, [0.0] * n, [0] * n, [False] * n)
        self._none_received = [False] * n
        self._raw = [[0, 0, 0, 0] for _ in range(n)]
        # per drive the command vector (COMMAND_OBJECTS, drive units) the codecs pick from
        self._commands = [[cia402.CW_ENABLE_OPERATION, 0, 0] for _ in range(n)]
        self.cycle = 0
        self.sync_counter = 0
        self.counts: Counter[str] = Counter()
        self.drive_counts: dict[str, Counter[str]] = {name: Counter() for name in self.names}
        self.recorder = recorder
        self._faults: list[LinkFault] = []
        self._node = {name: specs[name][0] + 1 for name in self.names}
        self._by_node = {node: name for name, node in self._node.items()}
        self.heartbeats = HeartbeatMonitor(
            self.names,
            [self._node[name] for name in self.names],
            settings.heartbeat_consumer_ms / 1000.0,
            now_s,
        )
        self._io: list[_BusIo] = []
        index = {name: i for i, name in enumerate(self.names)}
        for b, (bus_settings, bus) in enumerate(zip(settings.buses, buses, strict=True)):
            io = _BusIo(b, bus_settings, bus, 1 if settings.sync_counter_overflow else 0)
            fd = bus_settings.protocol == "fd"
            for name in bus_settings.drives:
                od = load_dictionary(self._node[name])
                for layout in read_layouts(od, "rx", bus_settings.protocol, self.integrity):
                    io.tx.append(_TxSlot(PdoCodec(layout, COMMAND_OBJECTS), index[name], fd))
                    io.frames.append(io.tx[-1].message)
                for layout in read_layouts(od, "tx", bus_settings.protocol, self.integrity):
                    io.rx[layout.cob_id] = _RxSlot(
                        PdoCodec(layout, STATUS_OBJECTS), index[name], name
                    )
            self._io.append(io)

    def set_controlword(self, controlword: int, drive: str | None = None) -> None:
        """The controlword sent from the next cycle on, to one drive or all (cia402.CW_*)."""
        for i, name in enumerate(self.names):
            if drive is None or name == drive:
                self._commands[i][0] = controlword
                self._expected[i] = cia402.expected_state(controlword)

    @property
    def controlwords(self) -> list[int]:
        """The controlword of every drive (:attr:`names` order) sent from the next cycle on."""
        return [command[0] for command in self._commands]

    def quick_stop(self) -> None:
        """Command a quick stop on every drive from the next cycle on (CiA 402 transition 11)."""
        self.set_controlword(cia402.CW_QUICK_STOP)

    def send(self, positions: Sequence[float], forces: Sequence[float], now_s: float) -> None:
        """Start a cycle: SYNC and the command frames on every bus.

        positions: target positions [m, rad] and forces: feed-forward forces / torques
        [N, Nm], both in :attr:`names` order (lists, or numpy arrays: taken as lists, since
        arithmetic on numpy scalars made a send three times slower). Raises
        :class:`ValueOutOfRange` (nothing sent) if a value does not fit its field.
        """
        if isinstance(positions, np.ndarray):
            positions = positions.tolist()
        if isinstance(forces, np.ndarray):
            forces = forces.tolist()
        cpu, fpu, commands = self._cpu, self._fpu, self._commands
        for i, (position, force) in enumerate(zip(positions, forces, strict=True)):
            try:
                c, f = round(position * cpu[i]), round(force / fpu[i])
            except (ValueError, OverflowError):
                c = f = None
            if c is None or not INT32_MIN <= c <= INT32_MAX:
                position_counts(f"{self.names[i]}.target_position", position, self.scalings[i])
            if f is None or not INT16_MIN <= f <= INT16_MAX:
                force_units(f"{self.names[i]}.torque_offset", force, self.scalings[i])
            command = commands[i]
            command[1] = c
            command[2] = f
        self.cycle += 1
        self._faults = faults = []
        overflow = self.settings.sync_counter_overflow
        self.sync_counter = self.sync_counter % overflow + 1 if overflow else 0
        recorder, wall = self.recorder, time.time()
        for io in self._io:
            if overflow:
                io.sync.data = _SYNC_PAYLOADS[self.sync_counter]
            for slot in io.tx:
                slot.counter = counter = (slot.counter + 1) & 0xFF
                if slot.whole:  # codec.encode inline: values, counter, CRC sealed
                    buffer = slot.buffer
                    slot.pack_into(buffer, 0, *commands[slot.drive], counter)
                    slot.message.data = slot.seal(buffer, slot.crc_start, slot.crc_offset)
                else:
                    slot.message.data = slot.codec.encode(commands[slot.drive], counter)
            send = io.bus.send
            try:
                for message in io.frames:
                    send(message)
                    if recorder is not None:
                        recorder.record(io.index, message, False, wall)
            except can.CanError as error:  # the rest of this bus's frames are not sent
                faults.append(SendFailed(io.name, message.arbitration_id, error))

    def receive(self, now_s: float, wait_s: float = 0.0) -> list[LinkFault]:
        """Finish the cycle: read every bus inbox, decode and check; returns its faults.

        wait_s: how long to wait for frames still missing [s] (0 when the simulated robot
        was polled in this thread: its frames are already there).
        """
        faults, cycle, recorder = self._faults, self.cycle, self.recorder
        self.status.received[:] = self._none_received
        incomplete = []  # the buses some status frame of this cycle is missing on
        deadline = time.perf_counter() + wait_s
        for io in self._io:
            recv, slots = io.bus.recv, io.rx
            pending = len(slots)
            waiting = False
            while True:
                message = recv(max(deadline - time.perf_counter(), 0.0) if waiting else 0.0)
                if message is None:
                    if waiting or pending <= 0 or wait_s <= 0.0:
                        break
                    waiting = True
                    continue
                slot = slots.get(message.arbitration_id)
                if slot is None:
                    self._other(io, message, now_s, faults)
                elif self._accept(slot, message.data, cycle, faults):
                    pending -= 1
                    waiting = waiting and pending > 0
                if recorder is not None:
                    recorder.record(io.index, message, True, message.timestamp)
            if pending:
                incomplete.append(io)
            if cycle % BUS_STATE_POLL_CYCLES == 0:
                self._poll_state(io, faults)
        for io in incomplete:
            for slot in io.rx.values():
                if slot.seen != cycle:
                    faults.append(MissingFrame(slot.name, slot.codec.cob_id, cycle))
        self._finish(faults)
        self.heartbeats.check(now_s, faults)
        for fault in faults:
            name = type(fault).__name__
            self.counts[name] += 1
            if fault.drive is not None:
                self.drive_counts[fault.drive][name] += 1
        return faults

    def _accept(self, slot: _RxSlot, data: bytearray, cycle: int, faults: list) -> bool:
        if len(data) != slot.length:
            faults.append(WrongLength(slot.name, slot.codec.cob_id, slot.length, len(data)))
            return False
        late = slot.seen == cycle
        if late:
            faults.append(LateFrame(slot.name, slot.codec.cob_id, cycle))
        values = slot.decode(data)
        if slot.integrity:
            offset = slot.crc_offset
            crc = slot.crc8(slot.crc_start, data, offset)
            if data[offset] != crc:
                faults.append(
                    CrcMismatch(slot.name, slot.codec.cob_id, crc, data[offset], bytes(data))
                )
                return False
            counter, previous = values[-1], slot.counter
            slot.counter = counter
            # integrity.counter_advance, inline: the advance must be 1..MaxDelta
            if previous is not None and not 1 <= (counter - previous) & 0xFF <= self.max_delta:
                faults.append(
                    CounterError(slot.name, slot.codec.cob_id, previous, counter, self.max_delta)
                )
                return False
        if slot.first is not None:
            self._raw[slot.drive][slot.first : slot.stop] = values[: slot.n]
        else:
            raw = self._raw[slot.drive]
            for k, value in zip(slot.pick, values, strict=False):
                raw[k] = value
        self.status.received[slot.drive] = True
        slot.seen = cycle
        return not late

    def _finish(self, faults: list) -> None:
        status, expected, cpu, fpu = self.status, self._expected, self._cpu, self._fpu
        for i, got in enumerate(status.received):
            if not got:
                continue
            word, position, velocity, force = self._raw[i]
            status.statusword[i] = word
            status.position[i] = position / cpu[i]
            status.velocity[i] = velocity / cpu[i]
            status.force[i] = force * fpu[i]
            if expected[i] == cia402.OPERATION_ENABLED:
                fine = word & cia402.OPERATION_ENABLED_MASK == cia402.OPERATION_ENABLED_VALUE
            else:
                fine = cia402.state_of(word) == expected[i]
            if not fine:
                faults.append(
                    DriveStateMismatch(self.names[i], expected[i], cia402.state_of(word), word)
                )
            if word & cia402.SW_FOLLOWING_ERROR:
                faults.append(FollowingErrorReported(self.names[i], word))
            if word & cia402.SW_INTERNAL_LIMIT:
                faults.append(InternalLimitActive(self.names[i], word))

    def _other(self, io: _BusIo, message: can.Message, now_s: float, faults: list) -> None:
        cob_id, data = message.arbitration_id, message.data
        if message.is_error_frame:
            status = data[1] if len(data) > 1 else 0
            if cob_id & CAN_ERR_BUSOFF:
                faults.append(BusOff(io.name, "error frame: bus off"))
            elif cob_id & CAN_ERR_CRTL and status & (
                CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE
            ):
                faults.append(BusErrorPassive(io.name, f"error frame: status 0x{status:02X}"))
            else:
                faults.append(UnexpectedFrame(io.name, cob_id, len(data)))
        elif HEARTBEAT_BASE < cob_id <= HEARTBEAT_BASE + 0x7F and len(data) == 1:
            self.heartbeats.feed(cob_id - HEARTBEAT_BASE, data[0], now_s, faults)
        elif EMCY_BASE < cob_id <= EMCY_BASE + 0x7F and len(data) == 8:
            code, register, extra = _EMCY.unpack_from(data)
            name = self._by_node.get(cob_id - EMCY_BASE)
            if name is None:
                faults.append(UnexpectedFrame(io.name, cob_id, len(data)))
            elif code != 0:  # code 0: "error reset or no error", the end of an episode
                faults.append(EmergencyReceived(name, code, register, extra))
        else:
            faults.append(UnexpectedFrame(io.name, cob_id, len(data)))

    def _poll_state(self, io: _BusIo, faults: list) -> None:
        state = io.bus.state
        if state == can.BusState.ERROR:
            faults.append(BusOff(io.name, "bus state ERROR"))
        elif state == can.BusState.PASSIVE:
            faults.append(BusErrorPassive(io.name, "bus state PASSIVE"))
