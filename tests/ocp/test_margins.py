"""Load-transfer bounds, the static force distribution and the C2 profiles, against
independent references (hand-computed ramps, rigid-body statics, finite differences)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solver.errors import InvalidParameters
from solver.ocp import SitParams, WalkParams
from solver.ocp.force_distribution import reference_wrenches
from solver.ocp.load_transfer import normal_force_bounds
from solver.ocp.profiles import lift_profile, smooth_step

BOTH = ("right_sole", "left_sole")
RIGHT = ("right_sole",)


def test_load_ramps_down_before_lift_off_and_up_after_touch_down() -> None:
    params = WalkParams(load_transfer_s=0.2, time_step_s=0.05, min_normal_force_n=20.0)
    contacts = [BOTH] * 6 + [RIGHT] * 4 + [BOTH] * 6
    bounds = normal_force_bounds(contacts, 0.05, params, 300.0)
    # left sole lifts after interval 5: its middles are 0.025, 0.075, ... s before lift-off
    for k, distance in zip((5, 4, 3, 2), (0.025, 0.075, 0.125, 0.175), strict=True):
        lower, upper = bounds[k]["left_sole"]
        assert upper == pytest.approx(300.0 * distance / 0.2)
        assert lower == pytest.approx(max(1.0, min(20.0, upper / 2)))
    assert bounds[1]["left_sole"] == (20.0, np.inf)  # before the ramp
    assert bounds[0]["left_sole"] == (20.0, np.inf)  # the motion start is no touch-down
    assert bounds[10]["left_sole"][1] == pytest.approx(300.0 * 0.025 / 0.2)  # lands at 10
    assert bounds[14]["left_sole"] == (20.0, np.inf)
    assert all(b["right_sole"] == (20.0, np.inf) for b in bounds)  # never lifts


def test_sit_has_the_minimum_load_throughout() -> None:
    bounds = normal_force_bounds([BOTH] * 5, 0.03, SitParams(min_normal_force_n=30.0), 300.0)
    assert all(b == {"right_sole": (30.0, np.inf), "left_sole": (30.0, np.inf)} for b in bounds)


def test_load_transfer_longer_than_half_a_support_is_refused() -> None:
    with pytest.raises(InvalidParameters, match=r"'load_transfer_s': 0\.7 s ramps down and up"):
        WalkParams(load_transfer_s=0.7, support_duration_s=1.2)


@pytest.mark.parametrize("com_xy", [(0.03, 0.05), (-0.04, -0.1), (0.1, 0.0), (0.0, 0.3)])
def test_reference_wrenches_balance_the_weight_statically(com_xy: tuple[float, float]) -> None:
    soles = {
        "right_sole": pin.SE3(np.eye(3), np.array([0.03, -0.115, 0.0])),
        "left_sole": pin.SE3(np.eye(3), np.array([0.13, 0.115, 0.0])),
    }
    com = np.array([*com_xy, 0.83])
    wrenches = reference_wrenches(soles, BOTH, com, 340.0)
    force = sum(w[:3] for w in wrenches.values())
    assert force == pytest.approx([0.0, 0.0, 340.0])
    assert all(w[2] >= 0.0 for w in wrenches.values())
    # moment of the sole wrenches about the point below the CoM: zero unless the CoM lies
    # beyond a sole along the line between them (the split then clips to one sole)
    total = sum(
        w[3:] + np.cross(soles[name].translation - np.append(com[:2], 0.0), w[:3])
        for name, w in wrenches.items()
    )
    axis = soles["left_sole"].translation[:2] - soles["right_sole"].translation[:2]
    share = np.dot(com[:2] - soles["right_sole"].translation[:2], axis) / np.dot(axis, axis)
    if 0.0 <= share <= 1.0:
        assert total == pytest.approx(np.zeros(3), abs=1e-9)


def test_single_support_puts_the_cop_under_the_com() -> None:
    sole = pin.SE3(np.eye(3), np.array([0.03, -0.115, 0.0]))
    (wrench,) = reference_wrenches(
        {"right_sole": sole}, RIGHT, np.array([0.05, -0.1, 0.8]), 300.0
    ).values()
    cop = np.array([-wrench[4], wrench[3]]) / wrench[2]
    assert cop == pytest.approx([0.02, 0.015])


@pytest.mark.parametrize("profile", [smooth_step, lift_profile])
def test_profiles_start_and_end_with_zero_velocity_and_acceleration(profile) -> None:
    h = 1e-4
    for s in (0.0, 1.0):
        velocity = (profile(s + h) - profile(s - h)) / (2 * h)
        acceleration = (profile(s + h) - 2 * profile(s) + profile(s - h)) / h**2
        assert abs(velocity) < 1e-6 and abs(acceleration) < 1e-3
    assert smooth_step(1.0) == 1.0 and lift_profile(0.5) == pytest.approx(1.0)
