"""The configuration a motion starts from: a named posture or the robot's measured pose.

A measured pose gives the 20 independent joints only (the hardware supervisor resolves
them from the actuators); the floating base follows from the contact state, which for a
start is both soles on the floor (after a completed sit, stand or walk, or a stop in a
double-support phase). The base is placed on the right sole, as for the named postures;
the left sole must then lie on the floor too, within :data:`FLOOR_TOLERANCE_M` and
:data:`LEVEL_TOLERANCE_RAD`, or the pose is not a double stance and no motion of this
project starts from it (docs/ocp.md, "Start").

The robot standing on both soles stands flat on both: what the measured joints put off the
floor (a few mm, a few mrad of tilt) is their tracking and measurement error. The motion
starts from the configuration closest to the measured joints with both soles flat on the
floor where they stand and the CoM where it is (:func:`flat_double_stance`). Planned
from the raw pose instead, one sole's contact was held in the air or tilted: with errors of
3 mrad on the rotary joints and 0.3 mm on the prismatic ones of the standing posture, 2 of 8
walks broke the MuJoCo replay's contact schedule (docs/ocp.md, "Start").
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import Infeasible
from solver.model import SOLE_FRAMES, ExoModel, placed_on_floor, posture
from solver.ocp.params import MEASURED, Params
from solver.ocp.targets import PostureTarget, solve_posture

# A sole 5 mm off the floor or tilted by 2 degrees is not standing on it: the measured
# pose after a completed motion differs from its plan by the tracking error (a few mm at
# the knee stroke, docs/supervisor.md), well inside these.
FLOOR_TOLERANCE_M = 0.005
LEVEL_TOLERANCE_RAD = 0.035
# Soles this close to flat on the floor are taken as they are (a named posture measured)
FLAT_TOLERANCE = 1e-9  # m and rad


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
    return flat_double_stance(exo, q)


def _on_floor(placement: pin.SE3) -> pin.SE3:
    """A sole placement moved onto the floor: z = 0, level, its x, y and heading kept."""
    heading = float(np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0]))
    translation = np.array([placement.translation[0], placement.translation[1], 0.0])
    return pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, heading), translation)


def flat_double_stance(exo: ExoModel, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The configuration closest to ``q`` (the posture IK of :mod:`solver.ocp.targets`)
    with both soles flat on z = 0 at their x, y and heading in ``q`` and the CoM where ``q``
    puts it; ``q`` itself if its soles are flat already (within FLAT_TOLERANCE).

    Raises Infeasible if that configuration leaves a Table II range or a Table I stroke.
    """
    placements = {name: exo.frame_placement(q, name) for name in SOLE_FRAMES}
    flat = {name: _on_floor(p) for name, p in placements.items()}
    if all(
        np.abs(pin.log6(flat[name].actInv(p)).vector).max() <= FLAT_TOLERANCE
        for name, p in placements.items()
    ):
        return q
    target = PostureTarget(flat, exo.com_m(q), q)
    return solve_posture(exo, target, "the measured pose on both soles")
