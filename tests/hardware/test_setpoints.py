"""The set-point table against the trajectory's nodes, finite differences and the limits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from solved import exo, solved

from hardware.motion import RobotSnapshot, SetpointTable, build_setpoints, preflight
from hardware.motion.setpoints import SetpointError, hermite, interval_forces
from solver.hybrid import shared_hybrid_model
from solver.model import actuators
from solver.model.harness import Harness

RATE_HZ = 500.0


@pytest.fixture(scope="module")
def sit_table() -> SetpointTable:
    return build_setpoints(exo(), solved("sit"), RATE_HZ)


def _at_rest(table: SetpointTable, **overrides: object) -> RobotSnapshot:
    values = {
        "position": table.position[0].copy(),
        "velocity": np.zeros(20),
        "bus_load": {"can0": 0.5, "can1": 0.6},
        "operational": dict.fromkeys(table.actuator_names, True),
    }
    return RobotSnapshot(**(values | overrides))


def test_rows_hit_every_node_exactly(sit_table: SetpointTable) -> None:
    traj = solved("sit")
    hybrid = shared_hybrid_model(exo())
    step = round(traj.time_step_s * RATE_HZ)
    assert sit_table.samples == traj.knots * step + 1
    rows = np.arange(0, sit_table.samples, step)
    np.testing.assert_allclose(sit_table.joint_position[rows], traj.q[:, 7:], atol=1e-12)
    np.testing.assert_allclose(sit_table.joint_velocity[rows], traj.v[:, 6:], atol=1e-9)
    for k in (0, traj.knots // 2, traj.knots):
        np.testing.assert_allclose(
            sit_table.position[rows[k]], hybrid.actuator_positions(traj.q[k, 7:]), atol=1e-12
        )
    assert sit_table.duration_s == pytest.approx(traj.time_s[-1] - traj.time_s[0])


def test_hermite_velocity_is_the_derivative_of_its_position() -> None:
    traj = solved("sit")
    t = np.linspace(traj.time_s[0] + 1e-3, traj.time_s[-1] - 1e-3, 997)
    h = 1e-6
    plus, _, _ = hermite(t + h, traj)
    minus, _, _ = hermite(t - h, traj)
    _, velocity, _ = hermite(t, traj)
    np.testing.assert_allclose(velocity, (plus - minus) / (2 * h), atol=1e-5)


def test_mean_acceleration_over_an_interval_is_the_ocps(sit_table: SetpointTable) -> None:
    traj = solved("sit")
    dt = traj.time_step_s
    _, v_start, _ = hermite(traj.time_s[:-1], traj)
    _, v_end, _ = hermite(traj.time_s[1:] - 1e-12, traj)
    np.testing.assert_allclose((v_end - v_start) / dt, traj.a[:, 6:], atol=1e-6)


def test_actuator_velocities_are_the_derivative_of_actuator_positions(
    sit_table: SetpointTable,
) -> None:
    """G_a yd against central differences of the resampled actuator positions."""
    dt = 1.0 / RATE_HZ
    same = sit_table.interval[:-2] == sit_table.interval[2:]  # no node inside the stencil
    central = (sit_table.position[2:] - sit_table.position[:-2]) / (2 * dt)
    scale = np.abs(sit_table.velocity).max()
    error = np.abs(central - sit_table.velocity[1:-1])[same].max()
    assert error <= 2e-3 * scale


def test_forces_are_held_over_each_interval(sit_table: SetpointTable) -> None:
    for k in (0, 7):
        rows = sit_table.force[sit_table.interval == k]
        assert np.ptp(rows, axis=0).max() == 0.0
    knee = sit_table.actuator_names.index("right_knee_actuator")
    assert np.abs(sit_table.force[:, knee]).max() > 50.0  # the knee carries the body [N]


def test_the_feed_forward_carries_the_harness_of_a_supported_motion() -> None:
    """With body-weight support the trunk vest lifts the upper body, so the six spine
    actuators together carry about the vest's force less; each leg carries what its sole
    pushes, the same for the same sole wrenches (the pelvic belt acts above the legs)."""
    sit = solved("sit")
    supported = replace(sit, params={**sit.params, "body_weight_support": 0.3})
    free, held = interval_forces(exo(), sit), interval_forces(exo(), supported)
    np.testing.assert_allclose(held[:, 6:], free[:, 6:], atol=1e-9)
    vest = next(a for a in Harness.of(exo(), 0.3).attachments if a.link == "backpack_link")
    lifted_n = (free[:, :6] - held[:, :6]).sum(axis=1)  # the struts lean: not exactly equal
    assert 0.5 * vest.force_n < lifted_n.min() and lifted_n.max() < 1.5 * vest.force_n


@pytest.mark.parametrize("rate", [0.0, -5.0, float("nan"), 1e5])
def test_bad_rates_are_refused(rate: float) -> None:
    with pytest.raises(SetpointError, match="rate_hz must be in"):
        build_setpoints(exo(), solved("sit"), rate)


def test_the_default_sit_passes_preflight_from_its_start(sit_table: SetpointTable) -> None:
    report = preflight(sit_table, _at_rest(sit_table))
    failed = {name: c for name, c in report.checks.items() if not c["passed"]}
    assert report.passed, failed
    assert set(report.to_dict()) == {"passed", "checks", "detail"}


def test_a_start_away_from_the_measured_pose_is_refused(sit_table: SetpointTable) -> None:
    measured = sit_table.position[0].copy()
    knee = sit_table.actuator_names.index("left_knee_actuator")
    measured[knee] += 0.01  # 1 cm: over the 3 mm tolerance
    report = preflight(sit_table, _at_rest(sit_table, position=measured))
    assert not report.passed
    assert not report.checks["start_offset_ratio"]["passed"]
    assert report.detail["start_offset_ratio"].startswith("left_knee_actuator")


def test_a_moving_robot_and_the_robot_state_are_refused(sit_table: SetpointTable) -> None:
    moving = np.zeros(20)
    moving[3] = 0.02
    names = sit_table.actuator_names
    report = preflight(
        sit_table,
        _at_rest(
            sit_table,
            velocity=moving,
            bus_load={"can0": 0.71},
            operational={**dict.fromkeys(names, True), names[5]: False},
            emcy={names[2]: "0x7300 sensor"},
        ),
    )
    for name in ("standing_still_ratio", "bus_load", "drives_not_operational", "active_emcy"):
        assert not report.checks[name]["passed"], name
    assert report.detail["drives_not_operational"] == names[5]


@settings(max_examples=25, deadline=None)
@given(
    row=st.integers(0, 10_000),
    actuator=st.integers(0, 19),
    column=st.sampled_from(["position", "velocity", "force"]),
    factor=st.floats(1.001, 10.0),
)
def test_every_out_of_limit_sample_is_refused(
    sit_table: SetpointTable, row: int, actuator: int, column: str, factor: float
) -> None:
    """A sample pushed beyond its Table I limit, anywhere, fails pre-flight."""
    spec = actuators()[actuator]
    row %= sit_table.samples
    values = getattr(sit_table, column).copy()
    limit = {"position": spec.upper, "velocity": spec.max_velocity, "force": spec.limit}[column]
    values[row, actuator] = limit * factor if limit > 0 else limit + 0.01 * factor
    report = preflight(replace(sit_table, **{column: values}), _at_rest(sit_table))
    check = {
        "position": "actuator_range_excess",
        "velocity": "actuator_speed_ratio",
        "force": "actuator_force_ratio",
    }[column]
    assert not report.checks[check]["passed"]
    assert not report.passed
