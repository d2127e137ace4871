"""Problem building: targets, reference postures, and infeasible requests naming the limit."""

from __future__ import annotations

import numpy as np
import pytest
from solved import exo, problem

from solver.errors import Infeasible
from solver.model import posture
from solver.ocp import SitParams, WalkParams, build_sit_problem, build_walk_problem


def test_sit_target_lowers_the_com_by_the_drop() -> None:
    sit = problem("sit")
    com0 = exo().com_m(posture(exo(), "standing"))
    np.testing.assert_allclose(sit.phases[0].com_target_m, com0 - [0, 0, 0.06], atol=1e-12)
    reached = exo().com_m(sit.phases[0].posture_target)
    np.testing.assert_allclose(reached, sit.phases[0].com_target_m, atol=2e-3)


def test_walk_targets_advance_each_foot_by_its_steps() -> None:
    walk = problem("walk")
    advance = walk.targets()["sole_advance_m"]
    np.testing.assert_allclose(advance["left_sole"], [0.2, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(advance["right_sole"], [0.2, 0.0, 0.0], atol=1e-12)
    assert walk.knots == 4 * (24 + 16) + 24


def test_com_drop_beyond_the_knee_stroke_is_infeasible() -> None:
    with pytest.raises(Infeasible) as caught:
        build_sit_problem(exo(), SitParams(com_drop_m=0.3))
    assert "knee range [-0.064, 0.09] m (Table II)" in caught.value.limit
    assert "CoM drop 0.3 m" in caught.value.detail


def test_step_longer_than_the_leg_allows_is_infeasible() -> None:
    with pytest.raises(Infeasible) as caught:
        build_walk_problem(exo(), WalkParams(step_length_m=0.8))
    assert "(Table II)" in caught.value.limit
    assert "step length 0.8 m" in caught.value.detail
    assert str(caught.value).startswith("infeasible: ")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_posture_jacobian_matches_central_differences(seed: int) -> None:
    """targets.PostureResidual.jacobian (Pinocchio's derivatives) against central
    differences of the residual, at random tangent offsets from a standing nominal with
    displaced soles and CoM (two soles, so every block of the residual is exercised)."""
    import pinocchio as pin

    from solver.ocp.problem import WALK_JOINT_WEIGHTS
    from solver.ocp.targets import PostureResidual, PostureTarget

    model = exo()
    nominal = posture(model, "standing")
    rng = np.random.default_rng(seed)
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, nominal)
    soles = {
        name: data.oMf[model.frame_id(name)] * pin.exp6(0.05 * rng.standard_normal(6))
        for name in ("left_sole", "right_sole")
    }
    target = PostureTarget(
        soles, model.com_m(nominal) + np.array([0.02, -0.01, -0.03]), nominal, WALK_JOINT_WEIGHTS
    )
    residual = PostureResidual(model, target)
    dq = 0.05 * rng.standard_normal(model.model.nv)
    step = 1e-6
    numeric = np.column_stack(
        [
            (residual(dq + step * e) - residual(dq - step * e)) / (2 * step)
            for e in np.eye(model.model.nv)
        ]
    )
    analytic = residual.jacobian(dq)
    assert analytic.shape == numeric.shape == (6 + 6 + 3 + model.model.nv, model.model.nv)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-4 * np.abs(numeric).max())


def test_a_posture_moved_along_the_floor_is_the_same_posture_moved() -> None:
    """solve_posture solves with the nominal base over the origin and memoises the answer:
    the answer at the target moved by (0.37, -0.21) m is the first one moved (the memo's
    hit, no IK solve), and both match the IK solved directly where the target lies."""
    import pinocchio as pin

    from solver.ocp import targets
    from solver.ocp.problem import WALK_JOINT_WEIGHTS

    model = exo()
    nominal = posture(model, "standing")
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, nominal)
    soles = {name: data.oMf[model.frame_id(name)] for name in ("left_sole", "right_sole")}
    soles["left_sole"] = pin.SE3(soles["left_sole"].rotation, soles["left_sole"].translation)
    soles["left_sole"].translation += np.array([0.08, 0.0, 0.0])  # half a step on
    com = model.com_m(nominal) + np.array([0.03, 0.04, 0.0])
    target = targets.PostureTarget(soles, com, nominal, WALK_JOINT_WEIGHTS)
    offset = np.array([0.37, -0.21, 0.0])
    moved = targets._moved(target, offset)

    targets._POSTURES.clear()
    first = targets.solve_posture(model, target, "a test posture")
    assert len(targets._POSTURES) == 1
    second = targets.solve_posture(model, moved, "a test posture, moved")
    assert len(targets._POSTURES) == 1  # the same key: no second IK
    np.testing.assert_allclose(second[:3], first[:3] + offset, atol=1e-12)
    np.testing.assert_array_equal(second[3:], first[3:])
    second[5] += 1.0  # a caller's change does not reach the memo
    np.testing.assert_array_equal(targets.solve_posture(model, target, "again"), first)

    for where in (target, moved):
        direct = targets._solve(model, where, "solved where it lies")
        memoised = targets.solve_posture(model, where, "memo")
        np.testing.assert_allclose(pin.difference(model.model, direct, memoised), 0.0, atol=1e-8)
