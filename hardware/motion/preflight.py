"""Pre-flight: every check a set-point table and the robot must pass before the first frame.

Each check is ``{value, limit, passed}`` like the solver's validation, so the API and the
console show one table. Limits:

- Table I position range, velocity and force of every actuator at every row (values are
  ratios to the limit, except the range: its excess in m or rad, limit 0);
- Table II range of every independent joint at every row (excess, limit 0);
- drive bounds on acceleration and jerk (:class:`DriveBounds`; Table I gives none): an
  actuator may reach its Table I speed in no less than ``accel_time_s`` (acceleration <=
  v_max / accel_time_s) and that acceleration in no less than ``jerk_time_s``. They bound
  what a drive can follow, not what a patient finds comfortable: comfort limits per joint
  group are the motion's own validation (docs/ocp.md). Both are measured on the
  trajectory's node grid by finite differences of the actuator positions, since the
  resampled rows only interpolate between nodes;
- the start: the table's first row within :class:`StartTolerance` of the measured actuator
  positions, the measured robot standing still and the table starting at rest (Franka
  refuses a motion whose start is not the measured pose or whose start velocity is not zero);
- the robot: bus load per bus <= 0.7, every drive operational, no active EMCY.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hardware.motion.setpoints import SetpointTable
from solver.model import actuators, independent_joint_names, joint_range

MAX_BUS_LOAD = 0.7


@dataclass(frozen=True)
class DriveBounds:
    """Acceleration and jerk bounds of the drives as times: accel_time_s [s] to reach the
    Table I speed, jerk_time_s [s] to reach the acceleration bound (0.05 s and 0.01 s: a
    servo drive's current loop and ramp; configuration, not a property of Table I)."""

    accel_time_s: float = 0.05
    jerk_time_s: float = 0.01


@dataclass(frozen=True)
class StartTolerance:
    """How close the measured robot must be to the table's start: position_m / position_rad
    for linear / rotary actuators, still_m_per_s / still_rad_per_s for standing still."""

    position_m: float = 0.003
    position_rad: float = 0.02
    still_m_per_s: float = 0.005
    still_rad_per_s: float = 0.03


@dataclass(frozen=True)
class RobotSnapshot:
    """What the supervisor measured before arming: actuator positions and velocities (20,
    Table I order), bus load per bus (0-1), per-drive operational flag and active EMCY."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    bus_load: Mapping[str, float]
    operational: Mapping[str, bool]
    emcy: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class PreflightReport:
    """``passed`` and every check ``{value, limit, passed}``; ``detail`` names the worst."""

    passed: bool
    checks: dict[str, dict[str, Any]]
    detail: dict[str, str]

    def to_dict(self) -> dict[str, Any]:
        """The JSON form the API answers (``{passed, checks, detail}``)."""
        return {"passed": self.passed, "checks": self.checks, "detail": self.detail}


def _check(value: float, limit: float) -> dict[str, Any]:
    return {"value": float(value), "limit": float(limit), "passed": bool(value <= limit)}


def _worst(names: tuple[str, ...], values: NDArray[np.float64], unit: str) -> str:
    per_actuator = values.max(axis=0)
    i = int(np.argmax(per_actuator))
    return f"{names[i]}: {per_actuator[i]:.4g}{unit}"


def _table_checks(
    table: SetpointTable, bounds: DriveBounds
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    specs = actuators()
    names = table.actuator_names
    lower = np.array([s.lower for s in specs])
    upper = np.array([s.upper for s in specs])
    speed = np.array([s.max_velocity for s in specs])
    effort = np.array([s.limit for s in specs])
    joints = independent_joint_names()
    j_lower = np.array([joint_range(n).lower for n in joints])
    j_upper = np.array([joint_range(n).upper for n in joints])
    excess = np.maximum(table.position - upper, lower - table.position)
    joint_excess = np.maximum(table.joint_position - j_upper, j_lower - table.joint_position)
    speed_ratio = np.abs(table.velocity) / speed
    force_ratio = np.abs(table.force) / effort
    dt = float(table.node_time_s[1] - table.node_time_s[0])
    accel = np.diff(table.node_position, n=2, axis=0) / dt**2
    accel_bound = speed / bounds.accel_time_s
    accel_ratio = np.abs(accel) / accel_bound
    jerk = np.diff(accel, axis=0) / dt
    jerk_ratio = np.abs(jerk) / (accel_bound / bounds.jerk_time_s)
    checks = {
        "actuator_range_excess": _check(excess.max(), 0.0),
        "joint_range_excess": _check(joint_excess.max(), 0.0),
        "actuator_speed_ratio": _check(speed_ratio.max(), 1.0),
        "actuator_force_ratio": _check(force_ratio.max(), 1.0),
        "actuator_acceleration_ratio": _check(accel_ratio.max() if accel.size else 0.0, 1.0),
        "actuator_jerk_ratio": _check(jerk_ratio.max() if jerk.size else 0.0, 1.0),
    }
    detail = {
        "actuator_range_excess": _worst(names, excess, " m|rad"),
        "joint_range_excess": _worst(joints, joint_excess, " m|rad"),
        "actuator_speed_ratio": _worst(names, speed_ratio, ""),
        "actuator_force_ratio": _worst(names, force_ratio, ""),
    }
    if accel.size:
        detail["actuator_acceleration_ratio"] = _worst(names, accel_ratio, "")
    if jerk.size:
        detail["actuator_jerk_ratio"] = _worst(names, jerk_ratio, "")
    return checks, detail


def _start_checks(
    table: SetpointTable, robot: RobotSnapshot, tolerance: StartTolerance
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    linear = np.array([s.kind == "linear" for s in actuators()])
    position_tol = np.where(linear, tolerance.position_m, tolerance.position_rad)
    still_tol = np.where(linear, tolerance.still_m_per_s, tolerance.still_rad_per_s)
    offset = np.abs(np.asarray(robot.position, dtype=float) - table.position[0]) / position_tol
    moving = np.abs(np.asarray(robot.velocity, dtype=float)) / still_tol
    start_speed = np.abs(table.velocity[0]) / still_tol
    names = table.actuator_names
    checks = {
        "start_offset_ratio": _check(offset.max(), 1.0),
        "standing_still_ratio": _check(moving.max(), 1.0),
        "start_at_rest_ratio": _check(start_speed.max(), 1.0),
    }
    detail = {
        "start_offset_ratio": _worst(names, offset[None, :], ""),
        "standing_still_ratio": _worst(names, moving[None, :], ""),
        "start_at_rest_ratio": _worst(names, start_speed[None, :], ""),
    }
    return checks, detail


def _robot_checks(robot: RobotSnapshot) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    load = max(robot.bus_load.values(), default=0.0)
    down = sorted(name for name, ok in robot.operational.items() if not ok)
    checks = {
        "bus_load": _check(load, MAX_BUS_LOAD),
        "drives_not_operational": _check(len(down), 0),
        "active_emcy": _check(len(robot.emcy), 0),
    }
    detail = {}
    if robot.bus_load:
        busiest = max(robot.bus_load, key=lambda name: robot.bus_load[name])
        detail["bus_load"] = f"{busiest}: {robot.bus_load[busiest]:.3f}"
    if down:
        detail["drives_not_operational"] = ", ".join(down)
    if robot.emcy:
        detail["active_emcy"] = ", ".join(f"{k}: {v}" for k, v in sorted(robot.emcy.items()))
    return checks, detail


def preflight(
    table: SetpointTable,
    robot: RobotSnapshot,
    bounds: DriveBounds | None = None,
    tolerance: StartTolerance | None = None,
) -> PreflightReport:
    """Every pre-flight check of ``table`` against the limits and the measured ``robot``."""
    checks: dict[str, dict[str, Any]] = {}
    detail: dict[str, str] = {}
    for part in (
        _table_checks(table, bounds or DriveBounds()),
        _start_checks(table, robot, tolerance or StartTolerance()),
        _robot_checks(robot),
    ):
        checks.update(part[0])
        detail.update(part[1])
    return PreflightReport(all(c["passed"] for c in checks.values()), checks, detail)
