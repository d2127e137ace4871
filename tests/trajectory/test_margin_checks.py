"""The balance and smoothness checks fail a trajectory that breaks a margin or a bound."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from solved import exo, solved

from solver.ocp.validation.balance_checks import balance_checks
from solver.ocp.validation.smoothness_checks import smoothness_checks

pytestmark = pytest.mark.slow


def _walk(**arrays: np.ndarray):
    return dataclasses.replace(solved("walk"), validation=None, **arrays)


def test_default_walk_passes_every_new_check() -> None:
    checks = {**balance_checks(exo(), solved("walk")), **smoothness_checks(solved("walk"))}
    assert all(item["passed"] for item in checks.values()), checks
    assert checks["min_cop_margin_m"]["limit"] == pytest.approx(0.03, abs=1e-5)


def test_cop_inside_the_sole_but_inside_the_margin_fails() -> None:
    wrench = solved("walk").contact_wrench.copy()
    fz = wrench[30, 0, 2]
    wrench[30, 0, 3] = 0.045 * fz  # CoP 4.5 cm sideways: 1.5 cm from the edge, margin 3 cm
    check = balance_checks(exo(), _walk(contact_wrench=wrench))["min_cop_margin_m"]
    assert check["value"] == pytest.approx(0.015, abs=1e-3) and not check["passed"]


def test_friction_beyond_the_share_of_mu_fails() -> None:
    wrench = solved("walk").contact_wrench.copy()
    wrench[30, 0, 0] = 0.5 * wrench[30, 0, 2]  # 0.5 > 0.6 x 0.7
    check = balance_checks(exo(), _walk(contact_wrench=wrench))["max_friction_ratio"]
    assert check["value"] == pytest.approx(0.5, abs=1e-3) and not check["passed"]


def test_a_sole_that_still_carries_its_load_at_lift_off_fails_the_ramp() -> None:
    traj = solved("walk")
    last = traj.phases.index("swing_1") - 1  # the last double-support interval
    lifting = traj.sole_frames.index("left_sole")  # the first swing is the left foot's
    wrench = traj.contact_wrench.copy()
    wrench[last, lifting, 2] = 150.0  # the ramp allows W x 0.025 s / 0.3 s = 28 N
    check = balance_checks(exo(), _walk(contact_wrench=wrench))["load_transfer_margin_N"]
    assert check["value"] < -100.0 and not check["passed"]


def test_a_lightly_loaded_sole_outside_the_ramps_fails() -> None:
    wrench = solved("walk").contact_wrench.copy()
    wrench[5, 0, 2] = 5.0
    check = balance_checks(exo(), _walk(contact_wrench=wrench))["min_normal_force_margin_N"]
    assert check["value"] == pytest.approx(-15.0, abs=0.1) and not check["passed"]


def test_a_sole_below_the_floor_fails() -> None:
    q = solved("walk").q.copy()
    q[40, 2] -= 0.002  # the whole robot 2 mm down at one node
    check = balance_checks(exo(), _walk(q=q))["min_sole_height_m"]
    assert check["value"] < -0.0015 and not check["passed"]


def test_a_jerk_spike_fails_its_group() -> None:
    traj = solved("walk")
    a = traj.a.copy()
    hip = 6 + traj.joint_names.index("right_hip_pitch")
    a[50, hip] = 5.0  # 5 rad/s^2 (bound 4) for one interval: a jerk near 100 rad/s^3
    checks = smoothness_checks(dataclasses.replace(traj, a=a))
    assert (
        checks["max_hip_acceleration"]["value"] == pytest.approx(5.0)
        and not checks["max_hip_acceleration"]["passed"]
    )
    assert checks["max_hip_jerk"]["value"] > 95.0 and not checks["max_hip_jerk"]["passed"]
    assert checks["max_knee_jerk"]["passed"]
