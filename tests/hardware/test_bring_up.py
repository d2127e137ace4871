"""Bring-up through canopen against the simulated robot: NMT, heartbeats, SDO configuration,
the CiA 402 state machine by SDO, quick stop and fault reset."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster
from hardware.canbus.dictionary import (
    ABORT_CONNECTION_OPTION,
    INTERPOLATION_PERIOD,
    RPDO_COMMUNICATION,
    TPDO_COMMUNICATION,
)
from hardware.canbus.settings import CanSettings
from hardware.errors import BringUpFailed
from hardware.sim.robot import SimulatedRobot


@pytest.fixture(scope="module")
def brought_up() -> Iterator[tuple[SimulatedRobot, CanMaster, list]]:
    settings = CanSettings.default().with_rate(500).with_channel_prefix(f"bu{time.time_ns()}-")
    robot = SimulatedRobot(settings)
    master = CanMaster(settings)
    with robot.serving():
        reports = master.bring_up()
        yield robot, master, reports
    master.close()
    robot.close()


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
