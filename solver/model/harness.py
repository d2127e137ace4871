"""Body-weight support: an overhead harness lifting the pelvis and the trunk (docs/wearer.md).

Gait rehabilitation unloads a patient with an overhead harness (a pelvic belt and a trunk
vest hung from a spreader bar on a rope to a counterweight or a motor; Hesse et al. 1995,
Lokomat, Andago): a vertical, upward force of a set fraction of the body weight. Here the
fraction s is of the whole weight in the harness, wearer plus robot, since the harness
carries both, and the force is constant over the motion (a counterweight or a
force-controlled winch), ``F = s (m_robot + m_wearer) g`` [N].

Two attachments share it, each lifting the same fraction s of the weight it holds: the trunk
vest on the backpack link (the spine platform, which carries the wearer's upper body,
:mod:`solver.model.wearer_segments`) takes ``s m_upper g``, the pelvic belt on the pelvis the
rest. Each attachment point is vertically above the CoM of the mass it holds in the
``standing`` posture, at its link's origin height. So every actuator's static load falls
with the same factor (1 - s): the spine's Stewart actuators as much as the legs', which a
pelvic belt alone would leave carrying the whole upper body.

The generalised force of a vertical world force f at a point x(q) of a link is J(q)^T f
(J the point's Jacobian, LOCAL_WORLD_ALIGNED); on the pelvis, the floating base, it is
[R^T f; p x R^T f; 0] in Pinocchio's free-flyer coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.memo import Memo
from solver.model.postures import posture
from solver.model.robot import ExoModel

GRAVITY_M_S2 = 9.81
TRUNK_LINK = "backpack_link"  # the trunk vest's link; its subtree is the upper body
PELVIS_LINK = "pelvis"


@dataclass(frozen=True)
class Attachment:
    """One harness attachment: link (frame) name, point in its frame [m], upward force [N]."""

    link: str
    point_m: NDArray[np.float64]
    force_n: float

    def wrench_local(self, rotation: NDArray) -> NDArray[np.float64]:
        """The attachment's wrench in its link frame at the link origin, for the link's world
        rotation: force R^T (0, 0, F) [N], torque p x force [Nm]."""
        force = np.asarray(rotation).T @ np.array([0.0, 0.0, self.force_n])
        return np.concatenate([force, np.cross(self.point_m, force)])


@dataclass(frozen=True)
class Harness:
    """The overhead harness of a motion: its attachments (empty without support)."""

    attachments: tuple[Attachment, ...]

    @property
    def force_n(self) -> float:
        """Total upward force [N]."""
        return float(sum(a.force_n for a in self.attachments))

    @classmethod
    def of(cls, exo: ExoModel, fraction: float) -> Harness:
        """Harness carrying ``fraction`` of the total weight of ``exo`` (robot + wearer)."""
        if fraction == 0.0:
            return cls(())
        return cls(tuple(replace(a, force_n=fraction * a.force_n) for a in _whole_weight(exo)))

    def point_mass_model(self, exo: ExoModel) -> pin.Model:
        """``exo``'s kinematic tree carrying only a point mass F_i / g at each attachment.

        The generalised force of an upward world force F at a point is J^T (F e_z): the
        torque that holds a point mass F / g against gravity. So Pinocchio's generalised
        gravity of this model is tau_h(q), and its gravity derivatives are d tau_h / dq.
        """
        model = exo.model.copy()
        for joint in range(len(model.inertias)):
            model.inertias[joint] = pin.Inertia.Zero()
        for attachment in self.attachments:
            frame = model.frames[exo.frame_id(attachment.link)]
            point = frame.placement.act(attachment.point_m)
            mass = pin.Inertia(attachment.force_n / GRAVITY_M_S2, point, np.zeros((3, 3)))
            model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + mass
        model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY_M_S2, 0.0, 0.0, 0.0]))
        return model

    def generalized_force(self, exo: ExoModel, q: NDArray) -> NDArray[np.float64]:
        """Generalised force (nv) at configuration q: sum of J_i(q)^T f_i [N, Nm]."""
        if not self.attachments:
            return np.zeros(exo.model.nv)
        model = self.point_mass_model(exo)
        return pin.computeGeneralizedGravity(model, model.createData(), q).copy()


class HarnessForce:
    """tau_h(q) and d tau_h / dq of one harness on one model, computed on the chain it pulls.

    tau_h = sum_i J_i(q)^T f_i depends only on the joints that move an attachment, the
    supports of the attachments' links (the floating base and the spine here), and acts only
    on their coordinates: every other row and column of tau_h and of its derivative is zero.
    So Pinocchio's generalised gravity of ``Harness.point_mass_model`` is taken on that chain
    alone, a model of those joints with the same placements and point masses (13 of 27
    coordinates, 12 of 26 velocities): 1.0 instead of 2.2 us, its derivatives 5.0 instead of
    13.1 us (the fddp backend evaluates both at every knot of every iteration), equal to
    the whole point-mass model's to the last bit (tests/wearer/test_harness.py).
    """

    def __init__(self, exo: ExoModel, harness: Harness):
        if not harness.attachments:
            raise ValueError("a harness without attachments (no support) exerts no force")
        whole = harness.point_mass_model(exo)
        chain = sorted(
            {
                joint
                for attachment in harness.attachments
                for joint in whole.supports[whole.frames[exo.frame_id(attachment.link)].parentJoint]
            }
            - {0}
        )
        model, index = pin.Model(), {0: 0}
        for joint in chain:
            index[joint] = model.addJoint(
                index[whole.parents[joint]],
                whole.joints[joint],
                whole.jointPlacements[joint],
                whole.names[joint],
            )
            model.appendBodyToJoint(index[joint], whole.inertias[joint], pin.SE3.Identity())
        model.gravity = whole.gravity
        self.model, self.data = model, model.createData()
        self.nv = whole.nv
        # the chain's coordinates in the whole model's q and v (a slice where contiguous)
        self.q_index = _index(whole.idx_qs, whole.nqs, chain)
        self.v_index = _index(whole.idx_vs, whole.nvs, chain)
        self.block = (
            (self.v_index, self.v_index)
            if isinstance(self.v_index, slice)
            else np.ix_(self.v_index, self.v_index)
        )

    def chain_force(self, q: NDArray) -> NDArray[np.float64]:
        """tau_h's rows on the chain (``v_index``) at configuration q (nq, or a state
        [q; v]) [N, Nm]; a view into Pinocchio's data, overwritten by the next call."""
        return pin.computeGeneralizedGravity(self.model, self.data, q[self.q_index])

    def chain_derivative(self, q: NDArray) -> NDArray[np.float64]:
        """d tau_h / dq on the chain (rows and columns ``v_index``, ``block`` in the whole
        nv x nv matrix; zero elsewhere) [N/m, Nm/rad]; overwritten by the next call."""
        return pin.computeGeneralizedGravityDerivatives(self.model, self.data, q[self.q_index])

    def force(self, q: NDArray) -> NDArray[np.float64]:
        """tau_h(q) (nv) [N, Nm], a new array."""
        tau = np.zeros(self.nv)
        tau[self.v_index] = self.chain_force(q)
        return tau


def _index(starts, sizes, joints: list[int]) -> slice | NDArray[np.int64]:
    """The coordinates of ``joints`` (their idx_q/nq or idx_v/nv), a slice where contiguous."""
    index = np.concatenate([np.arange(starts[j], starts[j] + sizes[j]) for j in joints])
    if np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


# exo.identity -> the attachments carrying the whole weight; a few models per process (one
# per wearer a worker or the API has planned for), each kept until MEMO_SIZE newer ones
MEMO_SIZE = 32
_WHOLE_WEIGHT: Memo[str, tuple[Attachment, ...]] = Memo(MEMO_SIZE)


def _whole_weight(exo: ExoModel) -> tuple[Attachment, ...]:
    """The attachments for a support of the whole weight (s = 1): pelvic belt and trunk
    vest above the CoMs of what they hold in ``standing``. Memoised per model: the posture
    and the subtree CoMs cost about 2.5 ms, and the feasibility analysis asks 80 times."""
    return _WHOLE_WEIGHT.get(exo.identity, lambda: _whole_weight_of(exo))


def _whole_weight_of(exo: ExoModel) -> tuple[Attachment, ...]:
    model, data = exo.model, exo.model.createData()
    q = posture(exo, "standing")
    pin.centerOfMass(model, data, q, True)  # with the CoM of every subtree
    pin.framesForwardKinematics(model, data, q)
    trunk_joint = model.frames[model.getFrameId(TRUNK_LINK)].parentJoint
    total, upper = float(data.mass[0]), float(data.mass[trunk_joint])
    upper_com, com = np.array(data.com[trunk_joint]), np.array(data.com[0])
    rest_com = (total * com - upper * upper_com) / (total - upper)
    return (
        _attachment(exo, data, PELVIS_LINK, rest_com, GRAVITY_M_S2 * (total - upper)),
        _attachment(exo, data, TRUNK_LINK, upper_com, GRAVITY_M_S2 * upper),
    )


def _attachment(
    exo: ExoModel, data: pin.Data, link: str, com_m: NDArray, force_n: float
) -> Attachment:
    """Attachment on ``link`` above the world point ``com_m``, at the link origin's height."""
    placement = data.oMf[exo.frame_id(link)]
    above = np.array([com_m[0], com_m[1], placement.translation[2]])
    point = np.array(placement.actInv(above))
    point.setflags(write=False)  # memoised and shared by every Harness of this model
    return Attachment(link, point, float(force_n))


def support_force_n(exo: ExoModel, fraction: float) -> float:
    """Upward harness force [N] for a support ``fraction`` of the total weight."""
    return float(fraction) * exo.total_mass_kg() * GRAVITY_M_S2
