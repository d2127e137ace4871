"""The MuJoCo scene is the exported robot: MuJoCo's own URDF parse against Pinocchio."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from solver.model import Wearer, build_model, posture
from solver.replay import InvalidGainScale, default_gains
from solver.replay.scene import build_scene, to_mujoco_qpos


@pytest.mark.parametrize("wearer", [None, Wearer(height_m=1.75, body_mass_kg=75.0)])
def test_mass_matrix_and_gravity_equal_pinocchio(wearer: Wearer | None) -> None:
    exo = build_model(wearer)
    rng = np.random.default_rng(0)
    q = posture(exo, "standing").copy()
    q[7:] += rng.uniform(-0.05, 0.05, 20)  # a non-symmetric posture, inside Table II
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)).coeffs()
    scene = build_scene(exo, default_gains(exo, q), 0.7)
    data = mujoco.MjData(scene.model)
    data.qpos[:] = to_mujoco_qpos(scene, exo, q)
    mujoco.mj_forward(scene.model, data)
    assert scene.model.body_mass.sum() == pytest.approx(exo.total_mass_kg(), rel=1e-9)
    assert data.subtree_com[1] == pytest.approx(exo.com_m(q), abs=1e-8)
    # MuJoCo's free joint moves the base in world axes, Pinocchio's in base axes
    rotation = pin.Quaternion(q[6], q[3], q[4], q[5]).matrix()
    change = np.eye(26)
    change[:3, :3] = rotation  # v_mujoco = T v_pinocchio
    order = np.concatenate([np.arange(6), scene.v_index])
    mass = np.zeros((26, 26))
    mujoco.mj_fullM(scene.model, data, mass)
    mass = mass[np.ix_(order, order)]
    reference = pin.crba(exo.model, exo.model.createData(), q)
    reference = np.triu(reference) + np.triu(reference, 1).T
    # the URDF prints 9 significant digits (positions) and 12 (inertias): 1e-6 is rounding
    assert change.T @ mass @ change == pytest.approx(reference, abs=1e-6)
    gravity = pin.computeGeneralizedGravity(exo.model, exo.model.createData(), q)
    assert change.T @ data.qfrc_bias[order] == pytest.approx(gravity, abs=1e-6)


def test_soles_sit_on_the_floor_and_only_they_collide() -> None:
    exo = build_model()
    q = posture(exo, "standing")
    scene = build_scene(exo, default_gains(exo, q), 0.7)
    data = mujoco.MjData(scene.model)
    data.qpos[:] = to_mujoco_qpos(scene, exo, q)
    mujoco.mj_forward(scene.model, data)
    for site, name in zip(scene.sole_sites, ("right_sole", "left_sole"), strict=True):
        assert data.site_xpos[site] == pytest.approx(exo.frame_placement(q, name).translation)
    colliding = scene.model.geom_contype != 0
    assert colliding.sum() == 3  # floor and two soles


def test_gains_follow_the_documented_rule() -> None:
    exo = build_model()
    q = posture(exo, "standing")
    gains = default_gains(exo, q)
    hip = exo.joint_names.index("left_hip_pitch")
    knee = exo.joint_names.index("left_knee")
    assert gains.kp[hip] == pytest.approx(176.0 / 0.02)  # full effort at 0.02 rad
    assert gains.kp[knee] == pytest.approx(662.0 / 0.002)  # full effort at 2 mm
    doubled = default_gains(exo, q, 2.0)
    assert doubled.kp == pytest.approx(2 * gains.kp) and doubled.kd == pytest.approx(2 * gains.kd)
    with pytest.raises(InvalidGainScale, match="positive finite number, got -1"):
        default_gains(exo, q, -1.0)
