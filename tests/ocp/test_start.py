"""Where a motion starts: named postures, the robot's measured pose, and what is refused."""

from __future__ import annotations

from typing import get_args

import numpy as np
import pinocchio as pin
import pytest

from solver.errors import Infeasible, InvalidParameters
from solver.model import SOLE_FRAMES, build_model, posture, posture_names
from solver.ocp import build_problem, parse_params
from solver.ocp.params import JOINT_COUNT, MEASURED, StartName
from solver.ocp.start import FLOOR_TOLERANCE_M, start_configuration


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


def test_a_sole_slightly_lower_goes_on_the_floor_the_other_just_above(exo) -> None:
    joints = posture(exo, "standing")[7:].copy()
    joints[exo.joint_names.index("left_knee")] -= 0.003  # left leg 3 mm longer
    q = start_configuration(
        exo, parse_params("sit", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    )
    heights = [exo.frame_placement(q, f).translation[2] for f in SOLE_FRAMES]
    assert min(heights) == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < max(heights) < FLOOR_TOLERANCE_M


def test_a_pose_on_one_sole_is_refused_naming_the_foot_in_the_air(exo) -> None:
    joints = posture(exo, "standing")[7:].copy()
    joints[exo.joint_names.index("left_knee")] += 0.02  # left foot 2 cm up: mid-swing
    params = parse_params("stand", {"start": MEASURED, "start_joints_rad": joints.tolist()})
    with pytest.raises(Infeasible) as caught:
        build_problem(exo, params)
    assert caught.value.limit == "both soles on the floor at the start"
    assert "left sole +20.0 mm above the right one" in caught.value.detail
