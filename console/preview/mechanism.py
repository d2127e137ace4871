"""What the preview draws at each node of a trajectory: the full series-parallel mechanism.

Every node's 20 independent joints are resolved through the hybrid model
(``HybridModel.resolve``: q = gamma(y), all 102 loop-closure constraints satisfied), and the
spanning tree's forward kinematics places every joint and cut-joint frame. A link is drawn as
a segment from its joint to each child joint and frame, so the Stewart legs, the hip and
ankle levers and rods and the knee linkage appear with both sides of every cut joint meeting:
the loops are visibly closed, and ``closure_gap_m`` says by how much. The CoM, the soles and
the support polygon come from the tree-abstraction model of the same wearer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.hybrid import HybridModel
from solver.model import ExoModel
from solver.model.support import convex_hull, sole_corners_m
from solver.trajectory import Trajectory

# Segment groups, each drawn in its own colour and thickness.
GROUPS = ("links", "spine", "parallel", "knee")
_MIN_LENGTH_M = 1e-6  # joints stacked at one point (virtual chains) draw no segment


def segment_group(name: str) -> str:
    """Group of the segment ending at joint or frame ``name``."""
    if name.startswith("spine_leg") or name.startswith(("spine_actuator", "spine_platform")):
        return "spine"
    if any(part in name for part in ("_rod_", "_motor_", "_attach_", "_lever")):
        return "parallel"
    if any(part in name for part in ("knee_support", "knee_seat", "knee_strut")):
        return "knee"
    return "links"


@dataclass(frozen=True)
class MechanismFrames:
    """Drawing data of every node k of a trajectory (world frame, m).

    segments: group -> (K, S, 2, 3) segment end points; joints: (K, J, 3) joint origins;
    cuts: (K, C, 3) cut-joint positions (the midpoint of the two frames); closure_gap_m: (K,)
    largest distance between the two frames of a spherical cut joint; com: (K, 3) centre of
    mass; soles: (K, 2, 4, 3) sole-plate corners; in_contact: (K, 2) per sole (node k shows
    interval k, the last node the last interval); support: per node the (P, 2) support
    polygon of the soles in contact; phases: per node the phase label.
    """

    time_s: NDArray[np.float64]
    segments: dict[str, NDArray[np.float64]]
    joints: NDArray[np.float64]
    cuts: NDArray[np.float64]
    closure_gap_m: NDArray[np.float64]
    com: NDArray[np.float64]
    soles: NDArray[np.float64]
    in_contact: NDArray[np.bool_]
    support: tuple[NDArray[np.float64], ...]
    phases: tuple[str, ...]
    sole_frames: tuple[str, ...]

    @property
    def nodes(self) -> int:
        """Number of nodes K."""
        return len(self.time_s)


def _segment_ends(model: pin.Model, frame_names: tuple[str, ...]) -> dict[str, list]:
    """Per group, the (start joint, end kind, end index) of every rigid segment."""
    ends: dict[str, list] = {group: [] for group in GROUPS}
    for i in range(2, model.njoints):  # 0: universe, 1: the free-flyer root
        if np.linalg.norm(model.jointPlacements[i].translation) > _MIN_LENGTH_M:
            ends[segment_group(model.names[i])].append((model.parents[i], "joint", i))
    for name in frame_names:
        frame_id = model.getFrameId(name)
        frame = model.frames[frame_id]
        if np.linalg.norm(frame.placement.translation) > _MIN_LENGTH_M:
            ends[segment_group(name)].append((frame.parentJoint, "frame", frame_id))
    return ends


def mechanism_frames(hybrid: HybridModel, exo: ExoModel, trajectory: Trajectory) -> MechanismFrames:
    """Resolve and place the mechanism at every node of ``trajectory``.

    Raises the hybrid model's errors (OutOfRange, LoopClosureError, ...) for a node the full
    model cannot assemble: a preview never shows a mechanism with open loops.
    """
    model, data = hybrid.model, hybrid.model.createData()
    frame_names = tuple(f.name for f in hybrid.tree.all_frames())
    ends = _segment_ends(model, frame_names)
    cut_pairs = [
        (model.getFrameId(c.frame_a), model.getFrameId(c.frame_b), c.kind == "spherical")
        for sub in hybrid.submechanisms
        for c in sub.cuts
    ]
    exo_data = exo.model.createData()
    nodes = trajectory.q.shape[0]
    segments = {g: np.zeros((nodes, len(ends[g]), 2, 3)) for g in GROUPS}
    joints = np.zeros((nodes, model.njoints - 1, 3))
    cuts = np.zeros((nodes, len(cut_pairs), 3))
    gap = np.zeros(nodes)
    com = np.zeros((nodes, 3))
    soles = np.zeros((nodes, len(trajectory.sole_frames), 4, 3))
    support = []
    interval = np.minimum(np.arange(nodes), trajectory.knots - 1)
    in_contact = trajectory.in_contact[interval]
    for k, q_tree in enumerate(trajectory.q):
        q = np.concatenate([q_tree[:7], hybrid.resolve(q_tree[7:]).q])
        pin.framesForwardKinematics(model, data, q)
        origin = [placement.translation for placement in data.oMi]
        for group in GROUPS:
            for s, (parent, kind, index) in enumerate(ends[group]):
                end = origin[index] if kind == "joint" else data.oMf[index].translation
                segments[group][k, s] = (origin[parent], end)
        joints[k] = np.array(origin[1:])
        for c, (a, b, spherical) in enumerate(cut_pairs):
            pa, pb = data.oMf[a].translation, data.oMf[b].translation
            cuts[k, c] = (pa + pb) / 2
            if spherical:
                gap[k] = max(gap[k], float(np.linalg.norm(pa - pb)))
        com[k] = pin.centerOfMass(exo.model, exo_data, q_tree)
        pin.framesForwardKinematics(exo.model, exo_data, q_tree)
        for i, frame in enumerate(trajectory.sole_frames):
            xy = sole_corners_m(exo, exo_data, frame)
            height = exo_data.oMf[exo.frame_id(frame)].translation[2]
            soles[k, i] = np.column_stack([xy, np.full(4, height)])
        touching = soles[k][in_contact[k]][:, :, :2].reshape(-1, 2)
        support.append(convex_hull(touching) if len(touching) else np.zeros((0, 2)))
    phases = tuple(trajectory.phases[i] for i in interval)
    return MechanismFrames(
        trajectory.time_s.copy(),
        segments,
        joints,
        cuts,
        gap,
        com,
        soles,
        in_contact,
        tuple(support),
        phases,
        trajectory.sole_frames,
    )
