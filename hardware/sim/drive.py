"""One simulated CiA 402 drive: the frames of a real drive, a servo plant behind them.

``canopen.LocalNode`` serves SDO, NMT (with its heartbeat producer, polled) and EMCY from
``drive.eds``; this class adds what LocalNode lacks: the CiA 402 state machine, the TPDOs on
SYNC, the RPDOs with the integrity checks, drive-side interpolation (0x60C2) and the
abort-connection option (0x6007: quick stop when no SYNC or RPDO arrives within 0x2003 ms).

The drive acts on controlword *changes*: after a stop of its own (fault, 0x6007) it stays
stopped until the master sends another command, so motion never restarts by itself.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import can
import canopen

from hardware.canbus import cia402
from hardware.canbus.codec import COMMAND_OBJECTS, INT16_MAX, INT16_MIN, STATUS_OBJECTS, PdoCodec
from hardware.canbus.dictionary import (
    ABORT_CONNECTION_OPTION,
    CONTROLWORD,
    CSP_MODE,
    FOLLOWING_ERROR_WINDOW,
    INTEGRITY_SETTINGS,
    INTERPOLATION_PERIOD,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    POSITION_ACTUAL,
    RATED_TORQUE,
    RPDO_COMMUNICATION,
    RPDO_TIMEOUT_MS,
    STATUSWORD,
    TORQUE_ACTUAL,
    VELOCITY_ACTUAL,
    load_dictionary,
)
from hardware.canbus.frame import Frame
from hardware.canbus.pdo_layout import read_layouts
from hardware.canbus.scaling import axis_scaling, rated_force_milli
from hardware.sim.encoder_noise import EncoderNoise
from hardware.sim.servo import ServoAxis
from solver.model.limits import ActuatorSpec


class DriveBus(Protocol):
    """What a drive needs of the simulated bus it sits on (``hardware.sim.robot.SimBus``)."""

    sync_overflow: int
    faults: Any  # the robot's FaultInjector: ``faults.drives[name]``

    def register_rpdos(self, drive: SimulatedDrive, cob_ids: tuple[int, ...]) -> None: ...

    def send_status(self, drive: SimulatedDrive, message: can.Message) -> None: ...


NOISE_COUNTS = 0.5  # encoder noise, standard deviation in counts (after 1-count quantisation)
QUICK_STOP_DECELERATION = {"m": 1.0, "rad": 10.0}  # m/s^2, rad/s^2
EMCY_RPDO_TIMEOUT = 0x8250
EMCY_PDO_LENGTH = 0x8210
_ABORT_STATES = {1: cia402.FAULT, 2: cia402.SWITCH_ON_DISABLED, 3: cia402.QUICK_STOP_ACTIVE}
# per state, the statusword before the live bits (following error, internal limit)
_STATUS_BASE = {
    state: cia402.statusword_of(state)
    | cia402.SW_REMOTE
    | (cia402.SW_FOLLOWS_TARGET if state == cia402.OPERATION_ENABLED else 0)
    for state in cia402.STATE_BITS
}
_OPERATION_ENABLED = cia402.OPERATION_ENABLED


class _RxPdo:
    """A command PDO as the drive receives it: its codec's parts and the last counter."""

    __slots__ = ("counter", "crc8", "crc_offset", "crc_start", "decode", "first", "integrity")
    __slots__ += ("length", "n", "pick", "stop")

    def __init__(self, codec: PdoCodec) -> None:
        self.length, self.decode, self.integrity = codec.length, codec.decode, codec.integrity
        self.crc8, self.crc_start, self.crc_offset = codec.crc8, codec.crc_start, codec.crc_offset
        self.pick, self.first, self.stop = codec.pick, codec.first, codec.stop
        self.n = len(codec.pick)
        self.counter: int | None = None


class _TxPdo:
    """A status PDO as the drive sends it: its codec's parts, counter and frame."""

    __slots__ = ("buffer", "codec", "counter", "crc_offset", "crc_start", "first", "integrity")
    __slots__ += ("message", "pack_into", "seal", "stop", "whole")

    def __init__(self, codec: PdoCodec, message: Frame) -> None:
        self.codec, self.message = codec, message
        self.pack_into, self.buffer, self.seal = codec.pack_into, codec.buffer, codec.seal
        self.crc_start, self.crc_offset, self.integrity = (
            codec.crc_start,
            codec.crc_offset,
            codec.integrity,
        )
        self.first, self.stop = codec.first, codec.stop
        self.whole = codec.pick == tuple(range(len(STATUS_OBJECTS)))  # the whole status
        self.counter = 0


class SimulatedDrive:
    """A drive of one Table I actuator with node ID ``node_id`` on the simulated ``bus``."""

    def __init__(
        self, spec: ActuatorSpec, node_id: int, bus: DriveBus, x0: float, noise: EncoderNoise
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.node_id = node_id
        self.bus = bus
        self.scaling = axis_scaling(spec)
        self.od = load_dictionary(node_id)
        self.node = canopen.LocalNode(node_id, self.od)
        rated = self.od[RATED_TORQUE].encode_raw(rated_force_milli(spec))
        self.node.set_data(RATED_TORQUE, 0, rated)
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        self.plant = ServoAxis.for_actuator(spec, x0)
        self._noise = noise.draw
        self.state = cia402.SWITCH_ON_DISABLED
        self.controlword = 0
        self.x_ref = x0
        self.qs_velocity = 0.0
        self.command = [0, 0, 0]  # COMMAND_OBJECTS in drive units, latched from the RPDOs
        self.fresh_command = False
        self.rx_errors: dict[str, int] = {"length": 0, "crc": 0, "counter": 0}
        self.sync_gaps = 0
        self.last_life_s: float | None = None
        self.load: list[float] = [0.0]
        self.load_index = 0
        self.next_load: list[float] | None = None  # taken up with the next command frame
        self._configured = False
        self._rx: dict[int, _RxPdo] = {}
        self._tx: list[_TxPdo] = []
        self._tx_whole: _TxPdo | None = None  # the one status PDO, when it carries it all
        self._nmt = self.node.nmt
        self._last_sync_counter: int | None = None

    # configuration, read when the drive enters OPERATIONAL
    def _value(self, index: int, subindex: int = 0) -> int:
        obj = self.od[index]
        variable = obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[subindex]
        return int(variable.decode_raw(self.node.get_data(index, subindex)))

    def _configure(self) -> None:
        protocol = "fd" if not self._value(RPDO_COMMUNICATION, 1) & 0x80000000 else "classic"
        self.integrity = bool(self._value(INTEGRITY_SETTINGS, 1))
        self.max_delta = self._value(INTEGRITY_SETTINGS, 2)
        value, index = self._value(INTERPOLATION_PERIOD, 1), self._value(INTERPOLATION_PERIOD, 2)
        self.period_s = value * 10.0**index
        self.rpdo_timeout_s = self._value(RPDO_TIMEOUT_MS) / 1000.0
        self.abort_option = self._value(ABORT_CONNECTION_OPTION)
        self.window = self._value(FOLLOWING_ERROR_WINDOW) / self.scaling.counts_per_unit
        rx = read_layouts(self.od, "rx", protocol, self.integrity, self._value)
        tx = read_layouts(self.od, "tx", protocol, self.integrity, self._value)
        self._rx = {layout.cob_id: _RxPdo(PdoCodec(layout, COMMAND_OBJECTS)) for layout in rx}
        fd = protocol == "fd"
        self._tx = [
            _TxPdo(
                PdoCodec(layout, STATUS_OBJECTS),
                Frame(
                    arbitration_id=layout.cob_id,
                    is_extended_id=False,
                    data=bytes(layout.frame_length),
                    is_fd=fd,
                    bitrate_switch=fd,
                ),
            )
            for layout in tx
        ]
        whole = len(self._tx) == 1 and self._tx[0].whole and self._tx[0].integrity
        self._tx_whole = self._tx[0] if whole else None
        self.frame_faults = self.bus.faults.drives[self.name]  # DriveFaults, read per frame
        self._send = self.bus.send_status
        self._counts_per_unit = self.scaling.counts_per_unit
        self._force_per_unit = self.scaling.force_per_unit
        self.bus.register_rpdos(self, tuple(self._rx))
        self._configured = True

    @property
    def configured(self) -> bool:
        """Whether the drive has read its PDO and supervision configuration (it does on
        entering OPERATIONAL)."""
        return self._configured

    def on_nmt(self) -> None:
        """After an NMT command on the bus: the configuration is read as the drive enters
        OPERATIONAL, in the bring-up, and not by the first SYNC after it (20 drives' object
        dictionaries read in the control loop's first cycle took 5-9 ms: missed deadlines
        at every rate)."""
        if self._nmt.state != "OPERATIONAL":
            self._configured = False
        elif not self._configured:
            self._configure()

    # SDO access to the live objects
    def _on_read(self, index: int, subindex: int, od: object) -> int | None:
        del subindex, od
        if index == STATUSWORD:
            return self.statusword()
        if index == POSITION_ACTUAL:
            return round(self.plant.x * self.scaling.counts_per_unit)
        if index == VELOCITY_ACTUAL:
            return round(self.plant.v * self.scaling.counts_per_unit)
        if index == TORQUE_ACTUAL:
            return round(self.plant.force / self.scaling.force_per_unit)
        if index == MODES_OF_OPERATION_DISPLAY:
            return self._value(MODES_OF_OPERATION)
        return None

    def _on_write(self, index: int, subindex: int, od: object, data: bytes) -> None:
        del subindex, od
        if index == CONTROLWORD:
            self.apply_controlword(int.from_bytes(data, "little"))

    # the CiA 402 state machine
    def apply_controlword(self, controlword: int) -> None:
        """Run the state machine for a controlword write (SDO, or an RPDO at SYNC)."""
        state = cia402.next_state(self.state, controlword, self.controlword)
        if state == cia402.OPERATION_ENABLED and self._value(MODES_OF_OPERATION) != CSP_MODE:
            state = self.state  # we only implement cyclic synchronous position
        if self.state == cia402.FAULT and state != cia402.FAULT:
            self.node.emcy.reset()
        if state == cia402.OPERATION_ENABLED and self.state != cia402.OPERATION_ENABLED:
            self.x_ref = self.plant.x  # start from where the axis stands
            self.last_life_s = None  # 0x6007 supervises from the first SYNC or RPDO on
        if state == cia402.QUICK_STOP_ACTIVE and self.state != cia402.QUICK_STOP_ACTIVE:
            self.qs_velocity = self.plant.v
        self.state = state
        self.controlword = controlword

    def enter_fault(self, code: int) -> None:
        """Fault reaction: power off, FAULT, EMCY ``code`` with the generic error bit."""
        self.state = cia402.FAULT
        self.node.emcy.send(code, 0x01)

    def statusword(self) -> int:
        """0x6041: the state bits plus remote, follows-target, limit and following error."""
        state, plant = self.state, self.plant
        word = _STATUS_BASE[state]
        if (
            state == cia402.OPERATION_ENABLED
            and self._configured
            and abs(self.x_ref - plant.x) > self.window
        ):
            word |= cia402.SW_FOLLOWING_ERROR
        if plant.limited:
            word |= cia402.SW_INTERNAL_LIMIT
        return word

    # the cyclic exchange (the hot path: 20 drives a cycle, each with its own frames)
    def on_rpdo(self, cob_id: int, data: bytearray, now_s: float) -> None:
        """Latch a command PDO (applied at the next SYNC) after the length and integrity
        checks; a failed check keeps the previous command and is counted."""
        pdo = self._rx[cob_id]
        if len(data) != pdo.length:
            self.rx_errors["length"] += 1
            self.node.emcy.send(EMCY_PDO_LENGTH, 0x10)
            return
        values = pdo.decode(data)
        if pdo.integrity:
            offset = pdo.crc_offset
            if data[offset] != pdo.crc8(pdo.crc_start, data, offset):
                self.rx_errors["crc"] += 1
                return
            previous, counter = pdo.counter, values[-1]
            pdo.counter = counter
            # integrity.counter_advance, inline: the advance must be 1..MaxDelta
            if previous is not None and not 1 <= (counter - previous) & 0xFF <= self.max_delta:
                self.rx_errors["counter"] += 1
                return
        if pdo.first is not None:
            self.command[pdo.first : pdo.stop] = values[: pdo.n]
        else:
            command = self.command
            for k, value in zip(pdo.pick, values, strict=False):
                command[k] = value
        if self.next_load is not None:  # the load of the motion this command starts
            self.load, self.load_index, self.next_load = self.next_load, 0, None
        self.fresh_command = True
        self.last_life_s = now_s

    def on_sync(self, counter: int | None, now_s: float) -> None:
        """SYNC: send the status sampled now, take the latched command, advance the plant.

        The hot path of the simulated robot (20 drives a cycle): written out in one method,
        with the codecs' parts prepared by ``_configure`` (docs/can-protocol.md has what it
        costs)."""
        if self._nmt.state != "OPERATIONAL":
            self._configured = False
            return
        if not self._configured:  # entered OPERATIONAL without an NMT frame on the bus
            self._configure()
        if counter is not None and self._last_sync_counter is not None:
            expected = self._last_sync_counter % self.bus.sync_overflow + 1
            self.sync_gaps += counter != expected
        self._last_sync_counter = counter
        self.last_life_s = now_s
        # the status PDOs sampled now, each through the bus's frame faults
        plant, cpu = self.plant, self._counts_per_unit
        word = self.statusword()
        x = plant.x
        force = round(plant.force / self._force_per_unit)
        if force > INT16_MAX:  # saturated in the field, as a drive reports it
            force = INT16_MAX
        elif force < INT16_MIN:
            force = INT16_MIN
        position = round(x * cpu + self._noise())
        velocity = round(plant.v * cpu)
        faults = self.frame_faults
        pdo = self._tx_whole
        if pdo is not None:  # CAN FD with integrity: one frame carries the whole status
            if faults.repeat_counter_frames > 0:
                faults.repeat_counter_frames -= 1
            else:
                pdo.counter = (pdo.counter + 1) & 0xFF
            buffer = pdo.buffer
            pdo.pack_into(buffer, 0, word, position, velocity, force, pdo.counter)
            message = pdo.message
            message.data = pdo.seal(buffer, pdo.crc_start, pdo.crc_offset)
            self._send(self, message)
        else:
            status = (word, position, velocity, force)
            for pdo in self._tx:
                if faults.repeat_counter_frames > 0:
                    faults.repeat_counter_frames -= 1
                else:
                    pdo.counter = (pdo.counter + 1) & 0xFF
                message = pdo.message
                message.data = pdo.codec.encode(status, pdo.counter)
                self._send(self, message)
        command = self.command
        if self.fresh_command and command[0] != self.controlword:
            self.apply_controlword(command[0])
        # the plant, one period on (drive-side interpolation from x_ref to the target)
        period = self.period_s
        loads, k = self.load, self.load_index
        load = loads[k] if k < len(loads) else loads[-1]
        self.load_index = k + 1
        state = self.state
        if state == _OPERATION_ENABLED:
            if self.fresh_command:
                self.x_ref = plant.step(
                    period,
                    self.x_ref,
                    command[1] / self._counts_per_unit,
                    command[2] * self._force_per_unit,
                    load,
                )
            else:
                self.x_ref = plant.step(period, self.x_ref, self.x_ref, 0.0, load)
        elif state == cia402.QUICK_STOP_ACTIVE:
            f_ff = command[2] * self._force_per_unit
            decel = QUICK_STOP_DECELERATION[self.scaling.unit] * period
            v = self.qs_velocity
            self.qs_velocity = math.copysign(max(abs(v) - decel, 0.0), v)
            target = self.x_ref + self.qs_velocity * period
            self.x_ref = plant.step(period, self.x_ref, target, f_ff, load)
        else:
            plant.hold()
            self.x_ref = plant.x

    def check_connection(self, now_s: float) -> None:
        """0x6007: react to a lost master (no SYNC or RPDO within the RPDO timeout)."""
        if (
            self.state == cia402.OPERATION_ENABLED
            and self.last_life_s is not None
            and now_s - self.last_life_s > self.rpdo_timeout_s
            and self.abort_option in _ABORT_STATES
        ):
            state = _ABORT_STATES[self.abort_option]
            if state == cia402.FAULT:
                self.enter_fault(EMCY_RPDO_TIMEOUT)
                return
            if state == cia402.QUICK_STOP_ACTIVE:
                self.qs_velocity = self.plant.v
            self.state = state
            self.node.emcy.send(EMCY_RPDO_TIMEOUT, 0x10)
