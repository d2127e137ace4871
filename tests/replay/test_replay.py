"""Every default motion survives its forward simulation, also with the PD gains halved and
doubled; a broken trajectory (torques scaled, a contact flag wrong, the base shifted) fails."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from solved import exo, solved

from solver.model import build_model
from solver.ocp.validation import validate
from solver.replay import ModelMismatch, replay
from solver.replay.result import COM_ERROR_LIMIT_M
from solver.replay.simulate import judged_intervals

MOTIONS = [(kind, backend) for kind in ("sit", "stand", "walk") for backend in ("fddp", "casadi")]


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "backend"), MOTIONS)
def test_default_motions_track_within_2_cm_at_every_gain_scale(kind: str, backend: str) -> None:
    traj = solved(kind, backend)
    checks = traj.validation["checks"]
    assert checks["replay_fell"]["value"] == 0.0 and checks["replay_com_error_m"]["passed"]
    for scale in (0.5, 2.0):
        result = replay(exo(), traj, gain_scale=scale)
        assert not result.fell, scale
        assert result.com_error_max_m <= COM_ERROR_LIMIT_M, scale
        assert result.passed, (scale, result)


def _walk(**changes: object):
    return dataclasses.replace(solved("walk"), validation=None, **changes)


@pytest.mark.slow
@pytest.mark.parametrize("scale", [0.0, 0.5])
def test_scaled_torques_fail_the_replay(scale: float) -> None:
    result = replay(exo(), _walk(tau=solved("walk").tau * scale))
    assert not result.passed
    if scale == 0.0:
        assert result.fell and result.com_error_max_m > COM_ERROR_LIMIT_M
    else:
        # half the feed-forward: the PD drives, critically damped for the inertia with the
        # drives' armature (docs/model.md), keep the CoM within about 15 mm, but the soles
        # touch down off the plan's schedule
        assert result.contact_mismatches > 0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("phase", "offset", "sole", "flag"), [("swing_1", 8, 1, True), ("support_1", 10, 0, False)]
)
def test_a_wrong_contact_flag_fails_the_replay(
    phase: str, offset: int, sole: int, flag: bool
) -> None:
    flags = solved("walk").in_contact.copy()
    k = solved("walk").phases.index(phase) + offset
    assert flags[k, sole] != flag
    flags[k, sole] = flag
    traj = _walk(in_contact=flags)
    result = replay(exo(), traj)
    assert result.contact_mismatches == 1 and not result.passed
    assert not validate(exo(), traj)["checks"]["replay_contact_mismatches"]["passed"]


@pytest.mark.slow
def test_a_shifted_base_fails_the_replay() -> None:
    q = solved("walk").q.copy()
    q[len(q) // 2 :, 0] += 0.03  # the plan's base jumps 3 cm forward half-way
    result = replay(exo(), _walk(q=q))
    assert not result.passed and result.com_error_max_m > 0.025
    lifted = solved("sit").q.copy()
    lifted[:, 2] += 0.03  # the whole sit planned 3 cm above the floor
    dropped = replay(exo(), dataclasses.replace(solved("sit"), q=lifted))
    assert not dropped.passed and dropped.final_sole_error_max_m > 0.025


def test_another_model_is_refused() -> None:
    other = dataclasses.replace(solved("sit"), model_identity="0" * 64)
    with pytest.raises(ModelMismatch, match="planned for model 000000000000"):
        replay(build_model(), other)


def test_contact_switches_are_excused_but_single_flips_are_judged() -> None:
    flags = np.array([[1, 1]] * 4 + [[1, 0]] * 6 + [[1, 1]] * 4 + [[0, 1]] + [[1, 1]] * 2, bool)
    judged = judged_intervals(flags, 0.05)  # landing window 0.1 s = 2 intervals
    assert not judged[3, 1]  # last contact interval before the lift-off
    assert judged[4:8, 1].all() and not judged[8:10, 1].any()  # the swing's last 0.1 s
    assert judged[14, 0]  # a single-interval flip of sole 0 is judged
    assert not judged[13, 0]  # the interval before it is the end of a contact


def test_the_harness_wrench_is_the_vertical_force_and_its_moment_about_the_com() -> None:
    """simulate._Run._apply_harness writes the cross product out for a vertical force: it
    must equal force (0, 0, F) and (point - CoM) x force, with np.cross as the reference, on
    a configuration off the plan's (a tilted, shifted base)."""
    import mujoco

    from solver.replay.gains import default_gains
    from solver.replay.scene import build_scene
    from solver.replay.simulate import _Run

    model = exo()
    sit = solved("sit")
    supported = dataclasses.replace(sit, params={**sit.params, "body_weight_support": 0.3})
    gains = default_gains(model, sit.q[0], 1.0)
    scene = build_scene(model, gains, 0.7)
    run = _Run(model, supported, scene, gains)
    assert len(run.harness_bodies) == 2
    data = run.data
    data.qpos[:3] += (0.03, -0.02, 0.01)
    data.qpos[3:7] = (0.98, 0.1, -0.12, 0.08)  # w, x, y, z: normalised by mj_forward's use
    data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
    mujoco.mj_forward(scene.model, data)
    run._apply_harness()
    for body, attachment in run.harness_bodies:
        point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ attachment.point_m
        force = np.array([0.0, 0.0, attachment.force_n])
        np.testing.assert_array_equal(data.xfrc_applied[body, :3], force)
        np.testing.assert_allclose(
            data.xfrc_applied[body, 3:], np.cross(point - data.xipos[body], force), atol=1e-12
        )
        assert abs(data.xfrc_applied[body, 3]) > 0.1  # a moment, not a trivial zero
