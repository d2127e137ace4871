"""The servo plant and the load: bandwidth, deflection under load, and the knee lagging
while standing up under the load of the stand motion (paper Sec. IV), through the bus."""

from __future__ import annotations

import math

import numpy as np
import pytest
from can_rig import Rig

from hardware.canbus.settings import CanSettings
from hardware.sim.load_profile import LoadProfile, load_profile_from_trajectory
from hardware.sim.servo import (
    BANDWIDTH_HZ,
    DAMPING_RATIO,
    END_STOP_MARGIN,
    FRICTION_PER_INERTIA,
    MAX_STEP_S,
    ServoAxis,
)
from solver.hybrid import shared_hybrid_model
from solver.model.limits import actuators

KNEE = 9  # right_knee_actuator in Table I order


def test_a_steady_load_deflects_by_load_over_stiffness() -> None:
    spec = actuators()[KNEE]
    axis = ServoAxis.for_actuator(spec, 0.0)
    for _ in range(3000):
        axis.step(0.001, 0.0, 0.0, 0.0, 300.0)
    stiffness = axis.mass * (2 * math.pi * BANDWIDTH_HZ) ** 2
    assert axis.x == pytest.approx(-300.0 / stiffness, rel=1e-3)
    axis.x, axis.v = 0.0, 0.0
    for _ in range(3000):
        axis.step(0.001, 0.0, 0.0, 300.0, 300.0)  # feed-forward cancels the load
    assert abs(axis.x) < 1e-9


def _reference_step(
    axis: ServoAxis, period_s: float, x_from: float, x_to: float, f_ff: float, f_load: float
) -> None:
    """The plant step as first written (before it was made leaner), the reference."""
    steps = max(1, math.ceil(period_s / MAX_STEP_S - 1e-9))
    dt = period_s / steps
    w = 2.0 * math.pi * BANDWIDTH_HZ * axis.gain_scale
    kp, kd = axis.mass * w * w, 2.0 * DAMPING_RATIO * axis.mass * w
    limit = axis.force_limit * axis.force_scale
    v_ref = (x_to - x_from) / period_s
    x, v, m = axis.x, axis.v, axis.mass
    limited = False
    for k in range(1, steps + 1):
        x_ref = x_from + (x_to - x_from) * k / steps
        force = kp * (x_ref - x) + kd * (v_ref - v) + f_ff
        if force > limit or force < -limit:
            force, limited = math.copysign(limit, force), True
        v += (force - f_load - FRICTION_PER_INERTIA * m * v) / m * dt
        if v > axis.velocity_limit or v < -axis.velocity_limit:
            v, limited = math.copysign(axis.velocity_limit, v), True
        x += v * dt
        if x < axis.lower - END_STOP_MARGIN or x > axis.upper + END_STOP_MARGIN:
            x = min(max(x, axis.lower - END_STOP_MARGIN), axis.upper + END_STOP_MARGIN)
            v = 0.0
    axis.x, axis.v, axis.force, axis.limited = x, v, force, limited


@pytest.mark.parametrize("period_s", [0.001, 0.002, 0.004, 0.0025])
def test_the_step_equals_the_reference_step(period_s: float) -> None:
    """Random set-points, loads, lag and saturation (force, velocity, end stops): the same
    trajectory to 1e-12 as the reference, step by step, every limit hit on the way."""
    rng = np.random.default_rng(7)
    hits = {"limited": 0, "end stop": 0}
    for spec in (actuators()[0], actuators()[6], actuators()[KNEE], actuators()[11]):
        span = spec.upper - spec.lower
        ours = ServoAxis.for_actuator(spec, spec.lower + span / 2)
        ref = ServoAxis.for_actuator(spec, ours.x)
        x_ref = ours.x
        for k in range(600):
            if k % 50 == 0:
                ours.gain_scale = ref.gain_scale = float(rng.choice([1.0, 0.3, 2.0]))
                ours.force_scale = ref.force_scale = float(rng.choice([1.0, 0.05]))
            target = spec.lower + span * float(rng.uniform(-0.2, 1.2))
            target = x_ref + float(np.clip(target - x_ref, -0.2 * span, 0.2 * span))
            f_ff, f_load = (float(f) * spec.limit for f in rng.uniform(-1.5, 1.5, 2))
            ours.step(period_s, x_ref, target, f_ff, f_load)
            _reference_step(ref, period_s, x_ref, target, f_ff, f_load)
            x_ref = target
            assert ours.x == pytest.approx(ref.x, abs=1e-12)
            assert ours.v == pytest.approx(ref.v, abs=1e-12)
            assert ours.force == pytest.approx(ref.force, abs=1e-12)
            assert ours.limited == ref.limited
            hits["limited"] += ours.limited
            hits["end stop"] += (
                not spec.lower - END_STOP_MARGIN < ours.x < spec.upper + (END_STOP_MARGIN)
            )
    assert hits["limited"] > 100 and hits["end stop"] > 10, hits


def test_the_step_response_matches_the_bandwidth() -> None:
    axis = ServoAxis.for_actuator(actuators()[0], 0.05)
    for _ in range(round(1 / (2 * math.pi * BANDWIDTH_HZ) / 0.0001)):
        axis.step(0.0001, 0.051, 0.051, 0.0, 0.0)
    # critically damped: 1 - (1 + 1) e^-1 = 26 % of the step after one time constant
    assert (axis.x - 0.05) / 0.001 == pytest.approx(1 - 2 / math.e, abs=0.05)


def test_load_profile_validation() -> None:
    with pytest.raises(Exception, match="strictly increasing"):
        LoadProfile(np.array([0.0, 0.0]), np.zeros((2, 20)))
    profile = LoadProfile(np.array([0.0, 1.0]), np.outer([0.0, 10.0], np.ones(20)))
    assert profile.resampled(3, 0.25) == [0.0, 2.5, 5.0, 7.5, 10.0]


@pytest.fixture(scope="module")
def stand():
    from solved import exo, solved  # tests/ocp/solved.py: each motion solved once a session

    traj = solved("stand")
    hybrid = shared_hybrid_model(exo())
    return traj, hybrid, load_profile_from_trajectory(exo(), traj)


def test_the_knee_lags_while_standing_up_under_load(stand) -> None:
    traj, hybrid, profile = stand
    assert profile.force.shape == (traj.knots + 1, 20)
    knee_load = np.abs(profile.force[:, KNEE]).max()
    assert knee_load > 100.0  # N: the knees carry the body while standing up
    reference = np.array([hybrid.actuator_positions(q[7:]) for q in traj.q])
    settings = CanSettings.default().with_rate(250)
    period = settings.period_s
    t = np.arange(0.0, traj.time_s[-1] - traj.time_s[0] + period / 2, period)
    ref = np.stack([np.interp(t, traj.time_s - traj.time_s[0], reference[:, j]) for j in range(20)])
    lag = {}
    for feed_forward in (False, True):
        rig = Rig(settings, start_positions=reference[0])
        try:
            loads = np.array([profile.resampled(j, period) for j in range(20)])
            rig.cycle(10, positions=list(reference[0]))
            rig.robot.apply_load(profile)
            errors = []
            for k in range(t.size):
                forces = list(loads[:, min(k, loads.shape[1] - 1)]) if feed_forward else None
                rig.cycle(1, positions=list(ref[:, k]), forces=forces)
                if k > 2:
                    measured = np.array(rig.exchange.status.position)
                    errors.append(np.abs(measured - ref[:, k - 2]))
            lag[feed_forward] = np.max(errors, axis=0)
        finally:
            rig.close()
    without, with_ff = lag[False], lag[True]
    assert without[KNEE] > 1e-3  # m: the knee deviates by millimetres, as the paper observed
    assert min(without[KNEE], without[16]) > without[:6].max()  # more than any spine actuator
    # the feed-forward takes the load away: 0.07 mm against 1.7 mm (1.0 mm while the load
    # led the feed-forward by a cycle)
    assert with_ff[KNEE] < 0.15 * without[KNEE]


def test_a_load_step_with_its_feed_forward_moves_no_axis() -> None:
    """The supervisor's loop sets each commanded pose's load after sending its frame (what
    ``SimulatedRobot.set_loads`` models); the drive applies the command one SYNC later, and
    the load must arrive with it. Then a load step matched by the same feed-forward step
    leaves the position loop nothing to do. (With the load applied at once it led the
    feed-forward by a cycle: a validated walk's 11 Nm step saturated an ankle motor.)"""
    settings = CanSettings.default().with_rate(250)
    rig = Rig(settings)
    try:
        ankle = rig.names.index("right_ankle_motor_3")
        drive = rig.robot.drive("right_ankle_motor_3")
        step_nm = 0.4 * drive.spec.limit
        rig.cycle(5)
        forces, deviation, excess = [0.0] * len(rig.names), [], []
        for k in range(40):
            forces[ankle] = step_nm if k >= 10 else 0.0
            rig.now += settings.period_s
            rig.exchange.send(rig.start, forces, rig.now)
            rig.robot.set_loads(forces)
            applied = drive.load[0]  # the load the plant carries at this SYNC [Nm]
            rig.robot.poll(rig.now)
            rig.exchange.receive(rig.now)
            deviation.append(abs(drive.plant.x - rig.start[ankle]))
            excess.append(abs(drive.plant.force - applied))
    finally:
        rig.close()
    assert max(deviation) < 1e-5  # rad: the feed-forward carried the step
    assert max(excess) < 0.02 * step_nm  # Nm: no transient of the position loop
