"""The load split the plan should follow: a static distribution of the weight over the soles.

In double support six wrench components per sole meet six equations of motion of the base:
the split of the load between the feet is not determined by the dynamics, and an optimiser
that is free to choose it pushes both soles onto their outer edges (issue 11). A joint
controller cannot hold such a split. The reference here is the static one a rigid body on two
soles would take: the CoM ground projection c is split by the lever rule along the segment
between the sole centres s_1, s_2, lambda = clip((c - s_1) . (s_2 - s_1) / |s_2 - s_1|^2,
0, 1), so sole 2 carries lambda W and sole 1 (1 - lambda) W, with no tangential force; both
soles carry the offset of c from that segment as the same CoP offset. In single support the
stance sole carries W with its CoP under the CoM. The backends penalise the deviation of each
contact wrench from this reference (``CostWeights.contact_force``, ``contact_moment``), so the
split follows the CoM and stays one a joint controller can reproduce.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


def _wrench(force_n: float, cop_offset_m: NDArray) -> NDArray[np.float64]:
    """World-aligned wrench at a sole centre of a normal force with its CoP offset (x, y)."""
    return np.array([0.0, 0.0, force_n, cop_offset_m[1] * force_n, -cop_offset_m[0] * force_n, 0.0])


def reference_wrenches(
    soles: Mapping[str, pin.SE3], contacts: tuple[str, ...], com_m: NDArray, weight_n: float
) -> dict[str, NDArray[np.float64]]:
    """Static reference wrench [fx, fy, fz (N), mx, my, mz (Nm)] of each contact sole at its
    centre, world-aligned axes, for CoM position ``com_m`` and total weight ``weight_n``."""
    com_xy = np.asarray(com_m, dtype=float)[:2]
    centres = [np.asarray(soles[name].translation[:2]) for name in contacts]
    if len(contacts) == 1:
        return {contacts[0]: _wrench(weight_n, com_xy - centres[0])}
    first, second = centres
    axis = second - first
    share = float(np.clip(np.dot(com_xy - first, axis) / np.dot(axis, axis), 0.0, 1.0))
    offset = com_xy - (first + share * axis)
    return {
        contacts[0]: _wrench((1.0 - share) * weight_n, offset),
        contacts[1]: _wrench(share * weight_n, offset),
    }
