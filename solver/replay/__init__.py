"""Forward simulation of planned trajectories in MuJoCo, an engine the planner does not share.

``replay(exo, trajectory)`` loads the exported tree URDF, plays the planned torques as
feed-forward with joint-level PD tracking on a floating base with frictional sole contacts,
and reports whether the robot fell, its CoM tracking error, sole slip and final sole
placement (:class:`ReplayResult`). See docs/trajectory-format.md ("replay" checks).
"""

from solver.replay.errors import InvalidGainScale, ModelMismatch, ReplayError
from solver.replay.gains import PdGains, default_gains
from solver.replay.result import ReplayResult
from solver.replay.simulate import replay

__all__ = [
    "InvalidGainScale",
    "ModelMismatch",
    "PdGains",
    "ReplayError",
    "ReplayResult",
    "default_gains",
    "replay",
]
