"""Match the full model's mass and CoM to the tree abstraction's.

`assemble` spreads every tree-abstraction link's mass over the real bodies (same total per
group, so the total mass is equal by construction). The hip and ankle modules are
point-symmetric about their centre, so their CoM stays on it, as in the tree abstraction.
The knee linkage and the Stewart legs move mass off the tree links' CoMs; we shift the
thigh's CoM (knee linkage) and the pelvis's CoM (Stewart legs) so that the first moments
agree exactly at the design configuration y = 0. Elsewhere the CoM differs by the linkage
motion only (reported by the tests and `exo hybrid check`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from solver.hybrid.hybrid_model import HybridModel
from solver.hybrid.spanning_tree import SpanningTree, to_pinocchio, to_urdf, vec
from solver.model.limits import LEG_SIDES


def _moments(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """First moments [kg m] of every joint's subtree at ``q``; ``data`` fits ``model``'s
    joints (a data of another model with the same joints does: only its buffers are used)."""
    pin.centerOfMass(model, data, q, True)
    return np.array([data.mass[j] * data.com[j] for j in range(model.njoints)])


def _shifted(tree: SpanningTree, body_name: str, moment: np.ndarray) -> SpanningTree:
    """Move ``body_name``'s CoM so that its first moment changes by ``moment`` (kg m)."""
    bodies = []
    for body in tree.bodies:
        if body.name == body_name:
            body = replace(body, com_m=vec(*(np.array(body.com_m) + moment / body.mass_kg)))
        bodies.append(body)
    return replace(tree, bodies=tuple(bodies))


def match_tree_abstraction(hybrid: HybridModel) -> SpanningTree:
    """The hybrid model's spanning tree with CoMs shifted to match at y = 0 (see module)."""
    exo_model = hybrid.exo.model
    q_tree = pin.neutral(exo_model)
    q_hybrid = np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], hybrid.resolve(np.zeros(20)).q])
    tree_moments = _moments(exo_model, exo_model.createData(), q_tree)
    # the hybrid model's own data: a fresh 128-DOF one took 7-63 ms to allocate on our host
    hybrid_moments = _moments(hybrid.model, hybrid.data, q_hybrid)
    tree = hybrid.tree
    for side in LEG_SIDES:
        joint = f"{side}_hip_yaw"
        delta = (
            tree_moments[exo_model.getJointId(joint)]
            - hybrid_moments[hybrid.model.getJointId(joint)]
        )
        tree = _shifted(tree, f"{side}_thigh", delta)
    # after the knee correction only the spine legs remain: correct them on the pelvis
    hybrid_moments = _moments(to_pinocchio(to_urdf(tree)), hybrid.data, q_hybrid)
    return _shifted(tree, "pelvis", tree_moments[1] - hybrid_moments[1])
