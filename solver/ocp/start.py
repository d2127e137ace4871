"""The configuration a motion starts from: a named posture or the robot's measured pose.

A measured pose gives the 20 independent joints only (the hardware supervisor resolves
them from the actuators); the floating base follows from the contact state, which for a
start is both soles on the floor (after a completed sit, stand or walk, or a stop in a
double-support phase). The base is placed on the right sole, as for the named postures;
the left sole must then lie on the floor too, within :data:`FLOOR_TOLERANCE_M` and
:data:`LEVEL_TOLERANCE_RAD`, or the pose is not a double stance and no motion of this
project starts from it (docs/ocp.md, "Start").
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import Infeasible
from solver.model import SOLE_FRAMES, ExoModel, placed_on_floor, posture
from solver.ocp.params import MEASURED, Params

# A sole 5 mm off the floor or tilted by 2 degrees is not standing on it: the measured
# pose after a completed motion differs from its plan by the tracking error (a few mm at
# the knee stroke, docs/supervisor.md), well inside these.
FLOOR_TOLERANCE_M = 0.005
LEVEL_TOLERANCE_RAD = 0.035


def start_configuration(exo: ExoModel, params: Params) -> NDArray[np.float64]:
    """q (nq) the motion ``params`` starts from, both soles on the floor z = 0.

    Raises Infeasible when a measured pose does not put both soles on the floor.
    """
    if params.start != MEASURED:
        return posture(exo, params.start)
    assert params.start_joints_rad is not None  # StartFrom checks it
    stance, other = SOLE_FRAMES
    q = placed_on_floor(exo, np.asarray(params.start_joints_rad), stance)
    sole = exo.frame_placement(q, other)
    height_m = float(sole.translation[2])
    tilt_rad = float(np.linalg.norm(pin.log3(sole.rotation)[:2]))
    if abs(height_m) > FLOOR_TOLERANCE_M or tilt_rad > LEVEL_TOLERANCE_RAD:
        raise Infeasible(
            "both soles on the floor at the start",
            f"the measured pose puts the {other.removesuffix('_sole')} sole "
            f"{height_m * 1000:+.1f} mm above the {stance.removesuffix('_sole')} one, "
            f"tilted {np.degrees(tilt_rad):.1f} deg (at most {FLOOR_TOLERANCE_M * 1000:g} mm "
            f"and {np.degrees(LEVEL_TOLERANCE_RAD):.0f} deg); a motion starts only from a "
            "double stance",
        )
    # The lower sole on the floor, the other at most FLOOR_TOLERANCE_M above it (its contact
    # is held where it is): no sole starts below the floor.
    q[2] -= min(height_m, 0.0)
    return q
