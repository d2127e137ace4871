"""Body-weight support: an overhead harness lifting the pelvis (docs/wearer.md).

Gait rehabilitation unloads a patient with an overhead harness (a pelvic harness on a rope
to a counterweight or a motor above the treadmill or the floor; Hesse et al. 1995, Lokomat,
Andago): a vertical, upward force of a set fraction of the body weight. Here the fraction is
of the whole weight in the harness, wearer plus robot, since the harness carries both: the
force is ``F = s (m_robot + m_wearer) g`` [N], vertical in the world, constant over the
motion (a counterweight or a force-controlled winch), acting at the harness point.

Harness point: on the pelvis (the floating base), vertically above the whole-body CoM of
the ``standing`` posture. The support then lifts the standing body without tilting it, and
the load it takes off the soles leaves their CoP where it was. Because the pelvis is the
base body, the force enters the equations of motion through the six base coordinates only:
with R the pelvis orientation and p the harness point in the pelvis frame, the generalised
force is ``[R^T f; p x R^T f; 0_20]`` (Pinocchio's free flyer: base velocity in the base
frame), f = (0, 0, F).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model.postures import posture
from solver.model.robot import ExoModel

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Harness:
    """The overhead harness of a motion: upward force [N] at a point of the pelvis [m]."""

    force_n: float
    point_m: NDArray[np.float64]

    @classmethod
    def of(cls, exo: ExoModel, fraction: float) -> Harness:
        """Harness carrying ``fraction`` of the total weight of ``exo`` (robot + wearer)."""
        return cls(support_force_n(exo, fraction), harness_point_m(exo))

    def force_in_base(self, q: NDArray) -> NDArray[np.float64]:
        """The harness force in the pelvis frame at configuration q, R^T (0, 0, F) [N]."""
        rotation = pin.XYZQUATToSE3(np.asarray(q[:7], dtype=float)).rotation
        return rotation.T @ np.array([0.0, 0.0, self.force_n])

    def generalized_force(self, q: NDArray, nv: int) -> NDArray[np.float64]:
        """Generalised force (nv) at configuration q: [R^T f; p x R^T f; 0] [N, Nm]."""
        tau = np.zeros(nv)
        if self.force_n == 0.0:
            return tau
        force = self.force_in_base(q)
        tau[:3] = force
        tau[3:6] = np.cross(self.point_m, force)
        return tau

    def base_derivative(self, q: NDArray) -> NDArray[np.float64]:
        """d(generalised force)/d(base orientation), the 6 x 3 block on the base's angular
        tangent: a local rotation dtheta turns R^T f into R^T f + (R^T f) x dtheta."""
        linear = _skew(self.force_in_base(q))
        return np.vstack([linear, _skew(self.point_m) @ linear])


def support_force_n(exo: ExoModel, fraction: float) -> float:
    """Upward harness force [N] for a support ``fraction`` of the total weight."""
    return float(fraction) * exo.total_mass_kg() * GRAVITY_M_S2


def harness_point_m(exo: ExoModel) -> NDArray[np.float64]:
    """Harness point in the pelvis frame [m]: above the standing CoM, at the pelvis origin."""
    q = posture(exo, "standing")
    pelvis = pin.XYZQUATToSE3(q[:7])
    point = np.array(pelvis.actInv(exo.com_m(q)))
    point[2] = 0.0
    return point


def _skew(x: NDArray) -> NDArray[np.float64]:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])
