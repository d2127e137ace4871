"""URDF round trip through Pinocchio, postures, balance and physically valid inertias."""

import numpy as np
import pinocchio as pin
import pytest

from solver.model import SOLE_FRAMES, UnknownPosture, build_model, posture
from solver.model.inertia import Inertial, box_inertial
from solver.model.support import margin_in_polygon_m, support_polygon_m


@pytest.fixture(scope="module")
def exo():
    return build_model()


def _to_urdf_order(exo, urdf_model, q):
    """Map a configuration of our model onto the URDF-parsed model, joint by joint."""
    q_urdf = pin.neutral(urdf_model)
    q_urdf[:7] = q[:7]
    for name in exo.joint_names:
        q_urdf[urdf_model.joints[urdf_model.getJointId(name)].idx_q] = q[exo.joint_q_index(name)]
    return q_urdf


def test_pinocchio_loads_the_urdf_as_the_same_model(exo):
    urdf_model = pin.buildModelFromXML(exo.urdf, pin.JointModelFreeFlyer())
    assert urdf_model.nq == exo.model.nq and urdf_model.nv == exo.model.nv
    assert pin.computeTotalMass(urdf_model) == pytest.approx(34.68, abs=1e-9)
    urdf_data, data = urdf_model.createData(), exo.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = pin.randomConfiguration(exo.model, -np.ones(27), np.ones(27))
        q[:3] = rng.uniform(-1, 1, 3)
        q_urdf = _to_urdf_order(exo, urdf_model, q)
        pin.framesForwardKinematics(exo.model, data, q)
        pin.framesForwardKinematics(urdf_model, urdf_data, q_urdf)
        for frame in (*SOLE_FRAMES, "backpack"):
            ours = data.oMf[exo.model.getFrameId(frame)]
            theirs = urdf_data.oMf[urdf_model.getFrameId(frame)]
            assert np.allclose(ours.homogeneous, theirs.homogeneous, atol=1e-12), frame
        assert np.allclose(
            pin.centerOfMass(exo.model, data, q),
            pin.centerOfMass(urdf_model, urdf_data, q_urdf),
            atol=1e-12,
        )


def test_urdf_carries_visual_geometry_for_every_massive_link(exo):
    assert exo.urdf.count("<visual>") == len(exo.description.links)
    assert "<box size=" in exo.urdf


@pytest.mark.parametrize("name", ["standing", "sitting"])
def test_posture_puts_both_soles_flat_on_the_ground(exo, name):
    q = posture(exo, name)
    placements = [exo.frame_placement(q, frame) for frame in SOLE_FRAMES]
    for placement in placements:
        assert placement.translation[2] == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(placement.rotation, np.eye(3), atol=1e-12)
    right, left = (p.translation for p in placements)
    assert right[0] == pytest.approx(left[0], abs=1e-12)
    assert right[1] == pytest.approx(-left[1], abs=1e-12)


@pytest.mark.parametrize("name", ["standing", "sitting"])
def test_posture_keeps_the_com_inside_the_support_polygon(exo, name):
    q = posture(exo, name)
    com = exo.com_m(q)
    assert com[1] == pytest.approx(0.0, abs=1e-12)  # symmetric
    margin = margin_in_polygon_m(com, support_polygon_m(exo, q, SOLE_FRAMES))
    assert margin > 0.03


def test_sitting_lowers_the_com_with_the_knee_stroke_and_pitched_hips(exo):
    standing, sitting = posture(exo, "standing"), posture(exo, "sitting")
    drop = exo.com_m(standing)[2] - exo.com_m(sitting)[2]
    assert 0.04 < drop < 0.12
    assert sitting[exo.joint_q_index("right_knee")] > 0.05
    assert sitting[exo.joint_q_index("left_hip_pitch")] > 0.1
    assert all(exo.model.lowerPositionLimit[7:] <= sitting[7:])
    assert all(sitting[7:] <= exo.model.upperPositionLimit[7:])


def test_unknown_posture_names_the_known_ones(exo):
    with pytest.raises(
        UnknownPosture,
        match=r"unknown posture 'lying'; known postures: "
        r"standing, sitting",
    ):
        posture(exo, "lying")


def test_every_link_inertia_is_physically_valid(exo):
    for inertia in exo.model.inertias[1:]:
        eigenvalues = np.linalg.eigvalsh(inertia.inertia)
        assert inertia.mass > 0 and eigenvalues.min() > 0
        a, b, c = eigenvalues
        assert a + b >= c - 1e-12  # triangle inequality of principal moments


def test_combined_inertial_matches_pinocchio():
    first = box_inertial(2.0, (0.1, 0.2, 0.3), np.array([0.1, 0.0, -0.2]))
    second = Inertial(
        0.7,
        np.array([-0.05, 0.3, 0.1]),
        np.array([[0.02, 0.001, 0.0], [0.001, 0.03, 0.002], [0.0, 0.002, 0.01]]),
    )
    ours = first.combined_with(second)
    theirs = pin.Inertia(first.mass_kg, first.com_m, first.inertia_kgm2) + pin.Inertia(
        second.mass_kg, second.com_m, second.inertia_kgm2
    )
    assert ours.mass_kg == pytest.approx(theirs.mass)
    assert np.allclose(ours.com_m, theirs.lever, atol=1e-14)
    assert np.allclose(ours.inertia_kgm2, theirs.inertia, atol=1e-14)


def test_margin_in_polygon_is_signed_distance():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert margin_in_polygon_m(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert margin_in_polygon_m(np.array([0.9, 0.5]), square) == pytest.approx(0.1)
    assert margin_in_polygon_m(np.array([2.0, 0.5]), square) == pytest.approx(-1.0)
    assert margin_in_polygon_m(np.array([2.0, 2.0]), square) == pytest.approx(-np.sqrt(2))
