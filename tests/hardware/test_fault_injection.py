"""Each injected fault is seen by the receiver as the right typed, counted link fault."""

from __future__ import annotations

from collections.abc import Iterator

import can
import pytest
from can_rig import Rig, faults_of

from hardware.canbus import cia402
from hardware.errors import (
    BusErrorPassive,
    BusOff,
    CounterError,
    CrcMismatch,
    DriveStateMismatch,
    EmergencyReceived,
    FollowingErrorReported,
    HeartbeatTimeout,
    InternalLimitActive,
    LateFrame,
    LinkFault,
    MissingFrame,
    UnexpectedFrame,
    WrongLength,
)

KNEE = "left_knee_actuator"


@pytest.fixture(autouse=True)
def _recovered(rig: Rig) -> Iterator[None]:
    assert faults_of(rig.cycle(3), LinkFault) == []
    yield
    rig.recover()


def test_a_single_dropped_frame(rig: Rig) -> None:
    rig.robot.faults.drop(KNEE)
    cycles = rig.cycle(3)
    assert [type(f) for c in cycles for f in c] == [MissingFrame]
    assert cycles[0][0].drive == KNEE
    assert rig.exchange.drive_counts[KNEE]["MissingFrame"] >= 1


def test_a_burst_beyond_max_delta_is_a_counter_jump(rig: Rig) -> None:
    rig.robot.faults.drop(KNEE, frames=rig.settings.max_counter_delta + 2)
    cycles = rig.cycle(8)
    assert len(faults_of(cycles, MissingFrame, KNEE)) == rig.settings.max_counter_delta + 3
    (jump,) = faults_of(cycles, CounterError, KNEE)
    assert jump.kind == "jumped"


def test_communication_loss_for_25_ms(rig: Rig) -> None:
    rig.robot.faults.drop_all(0.025)
    cycles = rig.cycle(40)
    lost = faults_of(cycles, MissingFrame)
    assert len({f.drive for f in lost}) == 20
    assert len(lost) >= 20 * 24
    assert faults_of(cycles, DriveStateMismatch) == []  # shorter than the drives' timeout


def test_communication_loss_beyond_the_drives_timeout(rig: Rig) -> None:
    rig.robot.faults.drop_all(rig.settings.rpdo_timeout_ms / 1000 + 0.010)
    cycles = rig.cycle(rig.settings.rpdo_timeout_ms + 30)
    # longer than the drives' RPDO timeout: they quick-stopped on their own (0x6007); their
    # EMCY went out while the bus was silent, so the statusword is what tells the master
    assert {m.actual for m in faults_of(cycles[-1:], DriveStateMismatch)} == {
        cia402.QUICK_STOP_ACTIVE
    }


def test_a_delayed_frame_is_missing_then_late(rig: Rig) -> None:
    rig.robot.faults.delay(KNEE, 0.0015)
    cycles = rig.cycle(4)
    rig.robot.faults.delay(KNEE, 0.0)
    cycles += rig.cycle(4)
    assert faults_of(cycles, MissingFrame, KNEE)
    assert faults_of(cycles, LateFrame, KNEE)


def test_a_corrupted_byte_fails_the_crc(rig: Rig) -> None:
    rig.robot.faults.corrupt(KNEE, byte=3)
    cycles = rig.cycle(2)
    (crc,) = faults_of(cycles, CrcMismatch, KNEE)
    assert crc.expected != crc.received or crc.data[3] != 0
    assert faults_of(cycles, MissingFrame, KNEE)  # the corrupted frame is not used


def test_a_repeated_counter(rig: Rig) -> None:
    rig.robot.faults.repeat_counter(KNEE)
    (repeat,) = faults_of(rig.cycle(2), CounterError, KNEE)
    assert repeat.kind == "repeated" and repeat.previous == repeat.received


def test_reordered_frames(rig: Rig) -> None:
    rig.robot.faults.reorder(KNEE)
    cycles = rig.cycle(3)
    (jump,) = faults_of(cycles, CounterError, KNEE)
    assert jump.kind == "jumped" and (jump.received - jump.previous) & 0xFF == 0xFF
    assert faults_of(cycles, MissingFrame, KNEE)


def test_a_silent_heartbeat_within_consumer_time_plus_a_cycle(rig: Rig) -> None:
    rig.robot.faults.silence_heartbeat(KNEE)
    timeout_s = rig.settings.heartbeat_consumer_ms / 1000
    period_s = rig.settings.heartbeat_producer_ms / 1000
    cycles = rig.cycle(round((timeout_s + period_s) / rig.settings.period_s) + 2)
    (silent,) = faults_of(cycles, HeartbeatTimeout, KNEE)
    assert timeout_s < silent.silent_s <= timeout_s + rig.settings.period_s + 1e-9


def test_an_emergency(rig: Rig) -> None:
    rig.robot.faults.emergency(KNEE, code=0x4310)
    (emcy,) = faults_of(rig.cycle(2), EmergencyReceived, KNEE)
    assert emcy.code == 0x4310


def _move(rig: Rig, drive: str, distance: float, cycles: int) -> list[list[LinkFault]]:
    i = rig.names.index(drive)
    target = list(rig.start)
    out = []
    for k in range(cycles):
        target[i] = rig.start[i] + distance * min(k / (cycles / 2), 1.0)
        out += rig.cycle(1, positions=target)
    return out


def test_a_lagging_drive_reports_following_error(rig: Rig) -> None:
    rig.robot.faults.lag(KNEE, 0.02)
    cycles = _move(rig, KNEE, 0.03, 200)
    assert faults_of(cycles, FollowingErrorReported, KNEE)


def test_a_saturated_drive_reports_internal_limit(rig: Rig) -> None:
    rig.robot.faults.saturate(KNEE, 0.001)
    cycles = _move(rig, KNEE, 0.01, 100)
    assert faults_of(cycles, InternalLimitActive, KNEE)


def test_a_drive_fault(rig: Rig) -> None:
    rig.robot.faults.fault(KNEE, code=0x5530)
    cycles = rig.cycle(2)
    assert [e.code for e in faults_of(cycles, EmergencyReceived, KNEE)] == [0x5530]
    (state,) = faults_of(cycles[-1:], DriveStateMismatch, KNEE)
    assert state.actual == cia402.FAULT


def test_error_passive_and_bus_off(rig: Rig) -> None:
    bus = "left_hip_knee"
    rig.robot.faults.error_passive(bus)
    (passive,) = faults_of(rig.cycle(1), BusErrorPassive)
    assert passive.bus == bus
    rig.robot.faults.bus_off(bus)
    cycles = rig.cycle(2)
    (off,) = faults_of(cycles, BusOff)
    assert off.bus == bus
    on_bus = {d for b in rig.settings.buses if b.name == bus for d in b.drives}
    assert {f.drive for f in faults_of(cycles, MissingFrame)} == on_bus


def test_wrong_length_and_unexpected_frames(rig: Rig) -> None:
    bus_settings = rig.settings.buses[0]
    rogue = can.Bus(interface="virtual", channel=bus_settings.channel)
    try:
        node = rig.names.index(bus_settings.drives[0]) + 1
        rig.exchange.send(rig.start, [0.0] * 20, rig.now)
        rogue.send(can.Message(arbitration_id=0x180 + node, is_extended_id=False, data=bytes(8)))
        rogue.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(2)))
        rig.robot.poll(rig.now)
        faults = rig.exchange.receive(rig.now)
        assert [f.received for f in faults if isinstance(f, WrongLength)] == [8]
        assert [f.cob_id for f in faults if isinstance(f, UnexpectedFrame)] == [0x123]
    finally:
        rogue.shutdown()


def test_the_drive_checks_the_masters_frames(rig: Rig) -> None:
    drive = rig.robot.drive(KNEE)
    before = dict(drive.rx_errors)
    bus_settings = next(b for b in rig.settings.buses if KNEE in b.drives)
    rogue = can.Bus(
        interface="virtual", channel=bus_settings.channel, protocol=can.CanProtocol.CAN_FD
    )
    try:
        rogue.send(
            can.Message(
                arbitration_id=0x200 + drive.node_id,
                is_extended_id=False,
                data=bytes(12),
                is_fd=True,
            )
        )
        rig.robot.poll(rig.now)
    finally:
        rogue.shutdown()
    assert drive.rx_errors["crc"] == before["crc"] + 1
