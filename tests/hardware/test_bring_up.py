"""Bring-up through canopen against the simulated robot: NMT, heartbeats, SDO configuration,
the CiA 402 state machine by SDO, quick stop and fault reset."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator

import pytest

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster, _FdPdoSizeFilter
from hardware.canbus.dictionary import (
    ABORT_CONNECTION_OPTION,
    INTERPOLATION_PERIOD,
    RPDO_COMMUNICATION,
    SUPPORTED_DRIVE_MODES,
    TPDO_COMMUNICATION,
)
from hardware.canbus.settings import CanSettings
from hardware.errors import BringUpFailed
from hardware.sim.robot import SimulatedRobot


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


BRING_UP_LOG = _Records()


@pytest.fixture(scope="module")
def brought_up() -> Iterator[tuple[SimulatedRobot, CanMaster, list]]:
    settings = CanSettings.default().with_rate(500).with_channel_prefix(f"bu{time.time_ns()}-")
    canopen_log = logging.getLogger("canopen")
    level = canopen_log.level
    canopen_log.addHandler(BRING_UP_LOG)
    canopen_log.setLevel(logging.DEBUG)
    try:
        robot = SimulatedRobot(settings)
        master = CanMaster(settings)
        with robot.serving():
            reports = master.bring_up()
            master.enable("spine_actuator_1")
            master.disable("spine_actuator_1")
    finally:
        canopen_log.removeHandler(BRING_UP_LOG)
        canopen_log.setLevel(level)
    with robot.serving():
        yield robot, master, reports
    master.close()
    robot.close()


def test_the_drives_read_their_configuration_on_entering_operational(brought_up) -> None:
    """Before any SYNC: the first cycle of the control loop must not read 20 object
    dictionaries (5-9 ms: missed deadlines at every rate)."""
    robot, _, _ = brought_up
    assert robot.drives and all(drive.node.nmt.state == "OPERATIONAL" for drive in robot.drives)
    assert all(drive.configured for drive in robot.drives)


def test_bring_up_logs_no_warning(brought_up) -> None:
    """canopen's PDO-size check (classic CAN's 8 bytes, wrong for our FD PDOs) and its
    'not a configured TPDO, fallback to SDO' printed hundreds of lines per bring-up."""
    warnings = [r.getMessage() for r in BRING_UP_LOG.records if r.levelno >= logging.WARNING]
    assert warnings == []
    assert BRING_UP_LOG.records  # the handler did hear canopen (its debug and info lines)


def test_the_pdo_size_filter_keeps_what_no_can_frame_holds() -> None:
    def record(bits: int) -> logging.LogRecord:
        return logging.LogRecord(
            "canopen.pdo.base", logging.WARNING, "", 0, "Max size of PDO exceeded (%d > 64)",
            (bits,), None,
        )  # fmt: skip

    size_filter = _FdPdoSizeFilter()
    assert not size_filter.filter(record(112))  # a 14-byte FD PDO: fine on CAN FD
    assert size_filter.filter(record(520))  # 65 bytes: too long for any CAN frame


def test_every_drive_is_found_and_read(brought_up) -> None:
    robot, _, reports = brought_up
    assert len(reports) == 20
    for report in reports:
        drive = robot.drive(report.name)
        assert report.state == cia402.SWITCH_ON_DISABLED
        assert report.position == pytest.approx(drive.plant.x, abs=1e-6)


def test_configuration_reached_the_drives(brought_up) -> None:
    robot, _, _ = brought_up
    drive = robot.drive("left_knee_actuator")
    assert drive.node.nmt.state == "OPERATIONAL"
    assert (drive._value(INTERPOLATION_PERIOD, 1), drive._value(INTERPOLATION_PERIOD, 2)) == (
        2,
        -3,
    )  # 500 Hz: 2 ms
    assert drive._value(ABORT_CONNECTION_OPTION) == 3
    assert not drive._value(RPDO_COMMUNICATION, 1) & 0x80000000  # FD PDO 1 enabled
    assert drive._value(TPDO_COMMUNICATION + 1, 1) & 0x80000000  # classic PDO 2 disabled


def test_enable_quick_stop_and_fault_reset_by_sdo(brought_up) -> None:
    robot, master, _ = brought_up
    name = "right_hip_motor_2"
    master.enable(name)
    assert robot.drive(name).state == cia402.OPERATION_ENABLED
    master.quick_stop(name)
    assert robot.drive(name).state == cia402.QUICK_STOP_ACTIVE
    robot.faults.fault(name)
    assert master.states()[name] == cia402.FAULT
    master.fault_reset(name)
    assert master.states()[name] == cia402.SWITCH_ON_DISABLED
    master.enable(name)
    assert master.states()[name] == cia402.OPERATION_ENABLED
    master.disable(name)
    assert master.states()[name] == cia402.SWITCH_ON_DISABLED


def test_a_missing_drive_is_named() -> None:
    settings = CanSettings.default().with_channel_prefix(f"lonely{time.time_ns()}-")
    master = CanMaster(settings)  # no simulated robot on these channels
    try:
        with pytest.raises(BringUpFailed, match="drive 'spine_actuator_1': heartbeat"):
            master.bring_up(timeout_s=0.05)
    finally:
        master.close()


def test_a_drive_without_csp_is_named() -> None:
    settings = CanSettings.default().with_channel_prefix(f"nocsp{time.time_ns()}-")
    robot, master = SimulatedRobot(settings), CanMaster(settings)
    drive = robot.drive("left_ankle_motor_2")
    drive.node.set_data(SUPPORTED_DRIVE_MODES, 0, drive.od[SUPPORTED_DRIVE_MODES].encode_raw(0x01))
    try:
        with robot.serving(), pytest.raises(BringUpFailed) as error:
            master.bring_up()
        assert "left_ankle_motor_2" in str(error.value) and "0x6502" in str(error.value)
    finally:
        master.close()
        robot.close()
