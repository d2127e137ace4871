"""Where a motion starts: named postures, the robot's measured pose, and what is refused."""

from __future__ import annotations

from typing import get_args

import numpy as np
import pinocchio as pin
import pytest

from hardware.motion.preflight import StartTolerance
from solver.errors import Infeasible, InvalidParameters
from solver.hybrid import shared_kinematic_model
from solver.model import SOLE_FRAMES, build_model, placed_on_floor, posture, posture_names
from solver.model.limits import actuators
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.params import JOINT_COUNT, MEASURED, StartName
from solver.ocp.start import start_configuration


@pytest.fixture(scope="module")
def exo():
    return build_model()


def test_start_choices_are_the_named_postures_and_measured() -> None:
    assert get_args(StartName) == (*posture_names(), MEASURED)


def test_each_motion_starts_where_it_always_did_by_default() -> None:
    assert parse_params("sit", {}).start == "standing"
    assert parse_params("stand", {}).start == "sitting"
    assert parse_params("walk", {}).start == "standing"


def test_measured_needs_the_joints_and_the_joints_need_measured() -> None:
    with pytest.raises(InvalidParameters, match="reads from the hardware supervisor") as caught:
        parse_params("stand", {"start": MEASURED})
    assert caught.value.field == "start"
    with pytest.raises(InvalidParameters, match="only with start 'measured'") as caught:
        parse_params("stand", {"start_joints_rad": [0.0] * JOINT_COUNT})
    assert caught.value.field == "start_joints_rad"
    for bad in ([0.0] * 19, [0.0] * 19 + [float("nan")], [0.0] * 19 + [True], "zeros"):
        with pytest.raises(InvalidParameters, match="20 finite numbers"):
            parse_params("stand", {"start": MEASURED, "start_joints_rad": bad})
    with pytest.raises(InvalidParameters, match="must be one of standing, sitting, measured"):
        parse_params("sit", {"start": "kneeling"})


def test_the_service_set_joints_are_not_a_form_field() -> None:
    from solver.ocp.params import parameter_specs

    names = {spec.name for spec in parameter_specs("stand")}
    assert "start" in names and "start_joints_rad" not in names


def test_a_measured_named_posture_is_that_posture(exo) -> None:
    for name in posture_names():
        q = posture(exo, name)
        params = parse_params("stand", {"start": MEASURED, "start_joints_rad": q[7:].tolist()})
        np.testing.assert_allclose(start_configuration(exo, params), q, atol=1e-12)


def test_a_measured_half_sat_pose_stands_on_both_soles(exo) -> None:
    joints = 0.5 * (posture(exo, "sitting")[7:] + posture(exo, "standing")[7:])
    problem = build_problem(
        exo, parse_params("stand", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    )
    q0 = problem.x0[: exo.model.nq]
    np.testing.assert_allclose(q0[7:], joints)
    for frame in SOLE_FRAMES:
        sole = exo.frame_placement(q0, frame)
        assert abs(sole.translation[2]) < 1e-9
        assert np.linalg.norm(pin.log3(sole.rotation)) < 1e-9
    assert not np.any(problem.x0[exo.model.nq :])  # at rest
    # the return to standing ends at the standing posture's CoM
    np.testing.assert_allclose(
        problem.phases[-1].com_target_m, exo.com_m(posture(exo, "standing")), atol=1e-12
    )


def _flat_on_floor(exo, q) -> None:
    """Both soles on z = 0 and level (the heading free)."""
    for frame in SOLE_FRAMES:
        sole = exo.frame_placement(q, frame)
        assert abs(sole.translation[2]) < 1e-6
        assert np.linalg.norm(pin.log3(sole.rotation)[:2]) < 1e-6


def test_a_sole_slightly_off_the_floor_goes_onto_it_with_the_closest_joints(exo) -> None:
    standing = posture(exo, "standing")
    joints = standing[7:].copy()
    joints[exo.joint_names.index("left_knee")] -= 0.003  # left leg 3 mm longer
    raw = placed_on_floor(exo, joints, SOLE_FRAMES[0])
    assert exo.frame_placement(raw, "left_sole").translation[2] < -1e-3  # below the floor
    q = start_configuration(
        exo, parse_params("sit", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    )
    _flat_on_floor(exo, q)
    np.testing.assert_allclose(exo.com_m(q), exo.com_m(raw), atol=2e-3)
    # the 3 mm taken up by the joints, a few mrad each
    assert np.abs(q[7:] - joints).max() < 0.01
    assert np.abs(q[7:] - joints).max() > 1e-4


def _measured_standing(exo, rng) -> np.ndarray:
    """The standing posture's joints with measurement errors: 3 mrad on the rotary joints,
    0.3 mm on the prismatic ones (knees and the spine's translations)."""
    prismatic = np.array(
        ["JointModelP" in exo.model.joints[exo.model.getJointId(n)].shortname()]
        for n in exo.joint_names
    ).ravel()
    scale = np.where(prismatic, 3e-4, 3e-3)
    return posture(exo, "standing")[7:] + rng.normal(size=JOINT_COUNT) * scale


@pytest.mark.parametrize("seed", range(3))
def test_a_measured_pose_with_joint_errors_starts_flat_within_the_start_check(exo, seed) -> None:
    """Both soles flat, the CoM kept, and every actuator within the pre-flight's start
    tolerance of where the measured joints put it, so the robot still passes the start check
    when the motion is armed (30 such poses: 0.42 of the tolerance at the median, 0.78 at
    most; docs/ocp.md, "Start")."""
    joints = _measured_standing(exo, np.random.default_rng(seed))
    params = parse_params("walk", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    q = start_configuration(exo, params)
    _flat_on_floor(exo, q)
    raw = placed_on_floor(exo, joints, SOLE_FRAMES[0])
    np.testing.assert_allclose(exo.com_m(q), exo.com_m(raw), atol=2e-3)
    hybrid = shared_kinematic_model(exo)
    moved = np.abs(hybrid.actuator_positions(q[7:]) - hybrid.actuator_positions(joints))
    linear = np.array([a.kind == "linear" for a in actuators()])
    tolerance = StartTolerance()
    limit = np.where(linear, tolerance.position_m, tolerance.position_rad)
    assert np.all(moved < limit), moved / limit


def test_a_walk_from_a_measured_pose_with_joint_errors_is_executable(exo) -> None:
    """Planned from the raw pose (one sole's contact held off the floor, both tilted) this
    walk's MuJoCo replay broke its contact schedule (2 mismatches; 2 of 8 such poses did);
    from both soles flat it passes every check, the replay included."""
    joints = _measured_standing(exo, np.random.default_rng(3))
    params = parse_params("walk", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    trajectory = solve(build_problem(exo, params), "fddp")
    assert trajectory.validation["passed"], {
        name: check
        for name, check in trajectory.validation["checks"].items()
        if not check["passed"]
    }


def test_a_pose_on_one_sole_is_refused_naming_the_foot_in_the_air(exo) -> None:
    joints = posture(exo, "standing")[7:].copy()
    joints[exo.joint_names.index("left_knee")] += 0.02  # left foot 2 cm up: mid-swing
    params = parse_params("stand", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    with pytest.raises(Infeasible) as caught:
        build_problem(exo, params)
    assert caught.value.limit == "both soles on the floor at the start"
    assert "left sole +20.0 mm above the right one" in caught.value.detail
