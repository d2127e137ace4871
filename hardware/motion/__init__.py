"""From an approved trajectory to what the loop streams: set-point table and pre-flight.

``build_setpoints(exo, trajectory, rate_hz)`` resamples a trajectory to the cycle rate and
maps it to the 20 actuators through ``solver.hybrid`` (positions, velocities, feed-forward
forces), all before arming, so the loop does no solving; ``preflight`` checks it against
every limit and against the measured robot.
"""

from hardware.motion.preflight import (
    DriveBounds,
    PreflightReport,
    RobotSnapshot,
    StartTolerance,
    preflight,
)
from hardware.motion.setpoints import SetpointTable, build_setpoints

__all__ = [
    "DriveBounds",
    "PreflightReport",
    "RobotSnapshot",
    "SetpointTable",
    "StartTolerance",
    "build_setpoints",
    "preflight",
]
