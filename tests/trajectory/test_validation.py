"""Validation reports numbers against limits, and fails when a trajectory breaks one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from solved import exo, solved

from solver.model import joint_range, posture
from solver.ocp.validation import validate

pytestmark = pytest.mark.slow


def _broken(**arrays: np.ndarray):
    return dataclasses.replace(solved("sit"), validation=None, **arrays)


def test_every_check_has_value_limit_and_passed() -> None:
    report = validate(exo(), solved("sit"))
    assert report["passed"]
    for name, item in report["checks"].items():
        assert set(item) == {"value", "limit", "passed"}, name
        assert isinstance(item["value"], float) and isinstance(item["passed"], bool)


def test_torque_beyond_the_effort_limit_fails() -> None:
    tau = solved("sit").tau.copy()
    knee = solved("sit").joint_names.index("right_knee")
    tau[5, knee] = 700.0  # knee actuator limit 662 N (Table I)
    report = validate(exo(), _broken(tau=tau))
    assert report["checks"]["torque_limit_violation"]["value"] == pytest.approx(38.0)
    assert not report["checks"]["torque_limit_violation"]["passed"]
    assert not report["checks"]["dynamics_residual"]["passed"]  # tau no longer explains a
    assert not report["passed"]


def test_joint_outside_its_range_fails() -> None:
    q = solved("sit").q.copy()
    q[10, 7 + solved("sit").joint_names.index("left_knee")] = 0.1  # range ends at 0.09 m
    check = validate(exo(), _broken(q=q))["checks"]["joint_range_violation"]
    assert check["value"] == pytest.approx(0.01) and not check["passed"]


def test_pulling_contact_force_fails_the_normal_force_check() -> None:
    wrench = solved("sit").contact_wrench.copy()
    wrench[7, 0, 2] = -5.0
    check = validate(exo(), _broken(contact_wrench=wrench))["checks"]["min_normal_force_N"]
    # the check reads the normal force in the sole's frame, a rotation of the world-aligned
    # wrench: exact up to rounding
    assert check["value"] == pytest.approx(-5.0, abs=1e-9) and not check["passed"]


def test_unavailable_actuator_checks_are_not_reported_as_passed() -> None:
    report = validate(exo(), solved("sit"))
    hybrid = {"actuator_range_violation", "actuator_velocity_violation", "actuator_force_violation"}
    assert bool(report["unavailable"]) != hybrid.issubset(report["checks"])


def test_non_finite_trajectory_fails_without_crashing() -> None:
    q = solved("sit").q.copy()
    q[5, 10] = np.nan
    report = validate(exo(), _broken(q=q))
    assert not report["passed"]
    assert report["checks"]["non_finite_values"]["value"] == 1.0


def test_a_jump_in_q_not_explained_by_v_fails_the_integration_check() -> None:
    q = solved("sit").q.copy()
    q[30, 7 + solved("sit").joint_names.index("left_ankle_pitch")] += 0.1  # v, a unchanged
    report = validate(exo(), _broken(q=q))
    check = report["checks"]["integration_residual"]
    assert check["value"] == pytest.approx(0.1, rel=1e-6) and not check["passed"]
    assert not report["passed"]


def test_a_not_matching_the_velocity_difference_fails() -> None:
    a = solved("sit").a.copy()
    a[12, 8] += 2.0  # v (and q) unchanged: a no longer is (v[k+1] - v[k]) / dt
    check = validate(exo(), _broken(a=a))["checks"]["acceleration_residual"]
    assert check["value"] == pytest.approx(2.0) and not check["passed"]


def test_consistent_q_v_a_pass_the_consistency_checks() -> None:
    checks = validate(exo(), solved("sit"))["checks"]
    assert checks["integration_residual"]["value"] < 1e-9
    assert checks["acceleration_residual"]["value"] < 1e-9


def test_a_solve_that_did_not_converge_fails_validation() -> None:
    stats = dataclasses.replace(solved("sit").stats, converged=False)
    report = validate(exo(), _broken(stats=stats))
    assert report["checks"]["solver_converged"] == {"value": 0.0, "limit": 1.0, "passed": False}
    assert not report["passed"]


def test_cop_outside_a_lightly_loaded_sole_fails() -> None:
    wrench = solved("sit").contact_wrench.copy()
    wrench[20, 0] = [0.0, 0.0, 5.0, 0.0, 1.0, 0.0]  # 5 N (1.5 % of the weight), CoP 0.2 m back
    check = validate(exo(), _broken(contact_wrench=wrench))["checks"]["min_cop_margin_m"]
    assert check["value"] < -0.05 and not check["passed"]


def test_cop_check_fails_when_no_sole_carries_1_n() -> None:
    wrench = solved("sit").contact_wrench.copy()
    wrench[..., 2] = 0.5
    check = validate(exo(), _broken(contact_wrench=wrench))["checks"]["min_cop_margin_m"]
    assert np.isnan(check["value"]) and not check["passed"]


def test_the_last_node_is_checked_against_the_actuator_strokes() -> None:
    traj = solved("sit")
    q = traj.q.copy()
    q[-1] = posture(exo(), "standing")
    spine_z = exo().joint_q_index("spine_z")
    q[-1, spine_z] = joint_range("spine_z").upper  # spine_actuator_1 at 0.1105 > 0.11 m
    report = validate(exo(), _broken(q=q))
    assert not report["unavailable"]
    check = report["checks"]["actuator_range_violation"]
    assert check["value"] == pytest.approx(5.3e-4, abs=1e-4) and not check["passed"]


def test_each_step_landing_is_checked_not_only_the_total_advance() -> None:
    walk = solved("walk")
    assert validate(exo(), walk)["checks"]["max_landing_error_m"]["value"] < 1e-3
    landings = {label: dict(item) for label, item in walk.targets["landing_m"].items()}
    x, y, z = landings["swing_2"]["position_m"]
    landings["swing_2"]["position_m"] = [x - 0.02, y, z]  # the second step 2 cm shorter
    moved = dataclasses.replace(
        walk, validation=None, targets={**walk.targets, "landing_m": landings}
    )
    check = validate(exo(), moved)["checks"]["max_landing_error_m"]
    assert check["value"] == pytest.approx(0.02, abs=1e-3) and not check["passed"]
