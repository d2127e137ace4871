"""The safety table of docs/safety.md, cycle by cycle on the real loop and the simulated
robot: each fault is detected within its bound and answered by its stop category."""

from __future__ import annotations

import loop_rig
import numpy as np
import pytest
from loop_rig import RATE_HZ, LoopRig, figure

from hardware.canbus import cia402
from hardware.supervisor.faults import QUICK_STOP_RAMP_S, STOP_RAMP_S, FaultClass
from hardware.supervisor.lifecycle import State
from hardware.supervisor.settings import SupervisorSettings
from solver.model.support import margin_in_polygon_m, support_polygon_m

KNEE = "right_knee_actuator"
PERIOD = 1.0 / RATE_HZ


def _midway(rig: LoopRig) -> None:
    rig.start()
    rig.cycle(int(0.4 * rig.table.samples))


def test_a_motion_runs_to_its_end_and_holds_there(rig: LoopRig) -> None:
    rig.start()
    duration = rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 30.0)
    assert duration == pytest.approx(rig.table.duration_s, abs=2 * PERIOD)
    assert rig.engine.faults == []
    assert rig.kinds()[-1] == "complete"
    rig.cycle(20)
    error = np.abs(rig.engine.measured_position - rig.table.position[-1])
    assert error.max() < 0.01  # held at the last pose [m or rad]


def test_an_operator_stop_slows_down_along_the_path_and_holds(rig: LoopRig) -> None:
    _midway(rig)
    s0 = rig.engine.playback.s
    rig.engine.request(rig_command("stop", FaultClass.OPERATOR_STOP, rig))
    took = rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 2.0)
    bound = STOP_RAMP_S + (rig.engine.settings.stop_cycles + 2) * PERIOD
    figure("operator stop: request to holding", took, bound)
    assert took <= bound
    travelled = rig.engine.playback.s - s0
    assert travelled == pytest.approx(0.5 * STOP_RAMP_S * RATE_HZ, rel=0.1)  # rows: half the ramp
    j = int(rig.engine.playback.s)
    assert np.abs(rig.engine.sent_position - rig.table.position[j]).max() < 0.01  # on the path
    assert rig.kinds()[-2:] == ["stopping", "standstill"]
    # the stop ends a started motion: the record says so whenever it is written
    assert rig.events[-1]["started"] is True


def rig_command(kind, code, rig):
    from hardware.supervisor.engine import Command

    return Command(kind, code, "tester", rig.now)


def test_communication_loss_for_25_ms_stops(rig: LoopRig) -> None:
    _midway(rig)
    rig.robot.faults.drop_all(0.030)
    detected = rig.run_until(lambda: rig.faults(FaultClass.COMMUNICATION_LOSS), 0.2)
    figure("communication loss (30 ms of no frames): detected after", detected, 0.025 + 2 * PERIOD)
    assert detected <= 0.025 + 2 * PERIOD
    assert rig.lifecycle.state is State.STOPPING


def test_isolated_losses_are_tolerated_and_counted(rig: LoopRig) -> None:
    _midway(rig)
    for lost in range(1, 20):
        rig.robot.faults.drop(KNEE, frames=1)
        rig.cycle(3)
        assert rig.engine.rejected >= lost
    assert rig.lifecycle.state is State.ACTIVE
    assert rig.engine.faults == []
    error = np.abs(rig.engine.measured_position - rig.engine.sent_position)
    figure("19 isolated losses: tolerated, counted; largest tracking error", error.max(), 0.01, "m")
    assert error.max() < 0.01


@pytest.mark.parametrize("inject", ["corrupt", "repeat_counter", "reorder"])
def test_damaged_frames_are_rejected_and_counted(rig: LoopRig, inject: str) -> None:
    _midway(rig)
    before = rig.engine.rejected
    getattr(rig.robot.faults, inject)(KNEE)
    rig.cycle(3)
    figure(f"{inject}: frames rejected (motion goes on)", rig.engine.rejected - before, 1, "frames")
    assert rig.engine.rejected > before
    assert rig.lifecycle.state is State.ACTIVE  # one frame is within the budget


def test_a_silent_drive_heartbeat_faults_within_the_consumer_time(rig: LoopRig) -> None:
    _midway(rig)
    rig.robot.faults.silence_heartbeat(KNEE)
    took = rig.run_until(lambda: rig.faults(FaultClass.DRIVE_HEARTBEAT_LOST), 0.5)
    consumer_s = rig.can.heartbeat_consumer_ms / 1000
    bound = consumer_s + rig.can.heartbeat_producer_ms / 1000 + PERIOD
    figure("silent drive heartbeat: detected after", took, bound)
    assert took <= bound
    assert rig.faults(FaultClass.DRIVE_HEARTBEAT_LOST)[0].actuator == KNEE
    assert rig.lifecycle.state is State.STOPPING


def test_a_lagging_drive_aborts_and_holds(rig: LoopRig) -> None:
    _midway(rig)
    rig.robot.faults.lag(KNEE, 0.02)
    took = rig.run_until(lambda: rig.faults(FaultClass.TRACKING_ERROR), 2.0)
    figure("lagging drive (loop bandwidth x 0.02): tracking error detected after", took, 2.0)
    assert rig.lifecycle.state is State.STOPPING
    rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 2.0)


def test_a_lost_console_heartbeat_stops_the_motion(rig: LoopRig) -> None:
    rig.start()
    rig.engine.console_deadline_s = rig.now + 0.2
    took = rig.run_until(lambda: rig.faults(FaultClass.CONSOLE_HEARTBEAT_LOST), 1.0)
    figure("console heartbeat lost (token of 0.2 s): stopped after", took, 0.2 + 2 * PERIOD)
    assert took == pytest.approx(0.2, abs=2 * PERIOD)
    assert rig.lifecycle.state is State.STOPPING


def test_an_emergency_stop_uses_the_quick_ramp(rig: LoopRig) -> None:
    _midway(rig)
    rig.engine.request(rig_command("stop", FaultClass.EMERGENCY_STOP, rig))
    took = rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 1.0)
    bound = QUICK_STOP_RAMP_S + (rig.engine.settings.stop_cycles + 2) * PERIOD
    figure("emergency stop: request to holding", took, bound)
    assert took <= bound


def test_a_drive_fault_is_category_0_and_ends_the_loop(rig: LoopRig) -> None:
    _midway(rig)
    rig.robot.faults.fault(KNEE)
    took = rig.run_until(lambda: not rig.engine.running, 0.5)
    figure("drive fault: category 0, loop ended after", took, 0.5)
    assert rig.lifecycle.state is State.FAULT
    assert rig.faults(FaultClass.DRIVE_FAULT)
    assert set(rig.exchange.controlwords) == {cia402.CW_QUICK_STOP}


def test_bus_off_stops(rig: LoopRig) -> None:
    _midway(rig)
    rig.robot.faults.bus_off("right_ankle")
    took = rig.run_until(lambda: rig.faults(FaultClass.BUS_ERROR), 0.2)
    figure("bus-off: detected after", took, 0.2)
    assert rig.lifecycle.state is State.STOPPING


def test_drives_quick_stop_on_their_own_when_the_master_falls_silent(rig: LoopRig) -> None:
    """A frozen master: no SYNC or RPDO; the drives' 0x6007 reaction, then the master sees it."""
    _midway(rig)
    timeout_s = rig.can.rpdo_timeout_ms / 1000
    for _ in range(int((timeout_s + 0.02) * RATE_HZ)):
        rig.now += PERIOD
        rig.robot.poll(rig.now)  # the drives run on; the master sends nothing
    assert {d.state for d in rig.robot.drives} == {cia402.QUICK_STOP_ACTIVE}
    rig.cycle(2)
    assert rig.faults(FaultClass.COMMUNICATION_LOSS) or rig.faults(FaultClass.LOOP_DEADLINE)
    assert rig.lifecycle.state is State.STOPPING


def test_a_late_cycle_beyond_the_budget_stops(shared_rig: LoopRig) -> None:
    shared_rig.reset(SupervisorSettings(deadline_budget_s=0.01))
    rig = shared_rig
    _midway(rig)
    rig.now += 0.015  # the loop stalled 15 ms
    rig.cycle()
    assert rig.faults(FaultClass.LOOP_DEADLINE)


def test_nothing_restarts_after_a_stop(rig: LoopRig) -> None:
    _midway(rig)
    rig.engine.request(rig_command("stop", FaultClass.OPERATOR_STOP, rig))
    rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 2.0)
    rig.engine.request(rig_command("start", None, rig))
    rig.cycle(20)
    assert rig.lifecycle.state is State.HOLDING  # start is only accepted when armed
    assert rig.engine.playback.standstill


def test_an_emergency_stop_mid_swing_holds_the_com_over_the_stance_sole() -> None:
    """The hold is planned, not frozen: the reference slows along the walk's path, so the
    held pose is one of the plan's, in single support with the CoM over the stance sole."""
    rig = LoopRig("walk")
    try:
        table = rig.table
        swing_rows = [j for j in range(table.samples) if len(table.soles_in_contact(j)) == 1]
        rig.start()
        rig.run_until(lambda: rig.engine.playback.s >= swing_rows[0] + 0.1 * RATE_HZ, 5.0)
        (stance,) = rig.engine.playback.soles_in_contact()
        rig.engine.request(rig_command("stop", FaultClass.EMERGENCY_STOP, rig))
        rig.run_until(lambda: rig.lifecycle.state is State.HOLDING, 1.0)
        playback = rig.engine.playback
        assert playback.soles_in_contact() == (stance,)
        held = round(playback.s)
        np.testing.assert_allclose(playback.position, table.position[held], atol=2e-3)
        exo, traj = loop_rig.exo(), loop_rig.solved("walk")
        q = traj.q[table.interval[held]].copy()  # the base of the plan at the hold
        q[7:] = table.joint_position[held]
        polygon = support_polygon_m(exo, q, (stance,))
        margin_m = margin_in_polygon_m(exo.com_m(q)[:2], polygon)
        assert margin_m > 0.02, f"CoM {margin_m * 1000:.1f} mm inside the {stance} only"
        errors = np.abs(rig.engine.measured_position - playback.position)
        assert errors.max() < 0.015  # the robot holds where the reference holds
    finally:
        rig.close()
