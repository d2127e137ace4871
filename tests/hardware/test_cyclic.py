"""The cyclic exchange on the virtual bus: tracking, scaling, quick stop, 0x6007, record."""

from __future__ import annotations

import can
import numpy as np
import pytest
from can_rig import Rig, faults_of

from hardware.canbus import cia402
from hardware.errors import DriveStateMismatch, EmergencyReceived, LinkFault, ValueOutOfRange


def test_a_clean_run_has_no_faults(rig: Rig) -> None:
    cycles = rig.cycle(100)
    assert [f for c in cycles for f in c] == []
    assert all(rig.exchange.status.received)
    for position, start in zip(rig.exchange.status.position, rig.start, strict=True):
        assert position == pytest.approx(start, abs=1e-4)


def test_the_drives_follow_a_ramp(rig: Rig) -> None:
    i = rig.names.index("right_knee_actuator")
    target = list(rig.start)
    for k in range(200):  # 10 mm in 200 ms, then hold 300 ms
        target[i] = rig.start[i] + 0.01 * min(k / 200, 1.0)
        assert rig.cycle(1, positions=target) == [[]]
    rig.cycle(300, positions=target)
    assert rig.exchange.status.position[i] == pytest.approx(target[i], abs=2e-5)
    rig.start = target


def test_out_of_range_command_sends_nothing(rig: Rig) -> None:
    positions = list(rig.start)
    positions[3] = 1e9
    cycle = rig.exchange.cycle
    with pytest.raises(ValueOutOfRange, match=r"spine_actuator_4\.target_position"):
        rig.exchange.send(positions, [0.0] * 20, rig.now)
    assert rig.exchange.cycle == cycle


def test_numpy_set_points_are_sent_as_the_lists_are(rig: Rig) -> None:
    """The supervisor sends numpy arrays: the drives latch the commands lists give, and a
    value that does not fit is refused with the same message (a Python float in it)."""
    positions = [x + 1e-4 * k for k, x in enumerate(rig.start)]
    forces = [0.5 * k for k in range(20)]
    rig.cycle(1, positions, forces)
    from_lists = [list(rig.robot.drive(name).command) for name in rig.names]
    rig.cycle(1, np.array(positions), np.array(forces))
    assert [list(rig.robot.drive(name).command) for name in rig.names] == from_lists
    positions[3] = float("inf")
    with pytest.raises(ValueOutOfRange, match=r"spine_actuator_4\.target_position = inf m"):
        rig.exchange.send(np.array(positions), np.array(forces), rig.now)


def test_quick_stop_through_the_cyclic_controlword(rig: Rig) -> None:
    rig.exchange.quick_stop()
    cycles = rig.cycle(5)
    assert faults_of(cycles[2:], LinkFault) == []  # expected state is now QUICK STOP ACTIVE
    assert {rig.robot.drive(n).state for n in rig.names} == {cia402.QUICK_STOP_ACTIVE}
    rig.recover()


def test_a_frozen_master_makes_the_drives_quick_stop(rig: Rig) -> None:
    rig.cycle(rig.settings.rpdo_timeout_ms + 5, send=False)  # the robot polled, no master
    assert {rig.robot.drive(n).state for n in rig.names} == {cia402.QUICK_STOP_ACTIVE}
    cycles = rig.cycle(2)
    emergencies = faults_of(cycles, EmergencyReceived)
    assert {e.code for e in emergencies} == {0x8250}
    assert len({e.drive for e in emergencies}) == 20
    mismatches = faults_of(cycles[-1:], DriveStateMismatch)
    assert {m.actual for m in mismatches} == {cia402.QUICK_STOP_ACTIVE}
    rig.cycle(5)
    # motion does not restart by itself: the unchanged enable command leaves them stopped
    assert {rig.robot.drive(n).state for n in rig.names} == {cia402.QUICK_STOP_ACTIVE}
    rig.recover()


def test_the_traffic_is_real_frames(rig: Rig) -> None:
    bus_settings = rig.settings.buses[2]
    spy = can.Bus(
        interface="virtual", channel=bus_settings.channel, protocol=can.CanProtocol.CAN_FD
    )
    try:
        rig.cycle(1)
        seen = []
        while (message := spy.recv(0.0)) is not None:
            seen.append(message)
        ids = [m.arbitration_id for m in seen if m.arbitration_id < 0x700]
        nodes = [rig.names.index(d) + 1 for d in bus_settings.drives]
        assert ids[0] == 0x080
        assert sorted(ids[1:]) == sorted([0x200 + n for n in nodes] + [0x180 + n for n in nodes])
        assert all(m.is_fd for m in seen if m.arbitration_id != 0x080 and m.arbitration_id < 0x700)
    finally:
        spy.shutdown()
