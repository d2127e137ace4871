"""S3/S6, the knees: prismatic actuator plus the passive support and seat linkage.

The knee actuator is the tree abstraction's prismatic knee joint (thigh -> shank along the
leg, positive = shortening stroke, Table I = Table II range); it is both the independent and
the actuated joint. A passive 1-DOF linkage in the leg's sagittal plane folds out behind the
leg as the leg shortens, so that the exoskeleton can serve as a chair (paper Sec. II-B):

- support dyad: arm (pivot A on the thigh) and rod (pivot B on the shank), cut at C;
- seat dyad: seat pan (pivot D on the arm) and seat link (pivot E on the thigh), cut at F;
- strut dyad: lower strut (pivot H on the shank) and upper strut (pivot I on the seat), cut J.

All pivots are revolute about the leg's y axis; each cut is a revolute cut joint of a planar
loop, 2 constraints (x and z in the thigh frame): 6 constraints, 7 tree joints, mobility 1.
Points below are the design positions (m, thigh frame, x forward, z up) at zero stroke.
"""

from __future__ import annotations

import numpy as np

from solver.hybrid.body_inertia import slender_rod
from solver.hybrid.spanning_tree import Body, CutJoint, Submechanism, TreeFrame, TreeJoint, vec
from solver.model.limits import actuators, joint_range

# Design points in the thigh frame at zero stroke, (x, z) in m.
PIVOTS: dict[str, tuple[float, float]] = {
    "A": (-0.05, -0.26),  # arm on thigh
    "B": (-0.05, -0.54),  # rod on shank (0.12 m below the knee joint)
    "C": (-0.17, -0.40),  # support apex (cut)
    "D": (-0.11, -0.33),  # seat on arm (arm midpoint)
    "E": (-0.05, -0.10),  # seat link on thigh
    "F": (-0.21, -0.20),  # seat apex (cut)
    "H": (-0.05, -0.70),  # lower strut on shank
    "I": (-0.16, -0.265),  # upper strut on seat
    "J": (-0.24, -0.47),  # strut apex (cut)
}

# Link masses in kg, taken out of the thigh and shank of the tree abstraction.
LINK_MASSES_KG: dict[str, float] = {
    "support_arm": 0.08,
    "support_rod": 0.07,
    "seat": 0.10,
    "seat_link": 0.04,
    "strut_lower": 0.03,
    "strut_upper": 0.03,
}
THIGH_SIDE = ("support_arm", "seat", "seat_link", "strut_upper")
SHANK_SIDE = ("support_rod", "strut_lower")


def _p(name: str) -> np.ndarray:
    x, z = PIVOTS[name]
    return np.array([x, 0.0, z])


def build_knee(side: str, name: str, thigh_length_m: float) -> tuple[Submechanism, list[Body]]:
    """One knee: the prismatic knee joint, six passive revolute joints, three cuts."""
    p = f"{side}_knee"
    thigh, shank = f"{side}_thigh", f"{side}_shank"
    knee_origin = np.array([0.0, 0.0, -thigh_length_m])
    spec = next(a for a in actuators() if a.submechanism == name)
    rng = joint_range(p)
    y_axis = vec(0, 1, 0)
    # (joint, parent body, child body, pivot, parent frame origin)
    passive = [
        ("support_arm", thigh, "A", np.zeros(3)),
        ("support_rod", shank, "B", knee_origin),
        ("seat", f"{p}_support_arm", "D", _p("A")),
        ("seat_link", thigh, "E", np.zeros(3)),
        ("strut_lower", shank, "H", knee_origin),
        ("strut_upper", f"{p}_seat", "I", _p("D")),
    ]
    joints = [
        TreeJoint(
            p, "prismatic", thigh, shank, vec(*knee_origin), vec(0, 0, 1), rng.lower, rng.upper
        )
    ]
    bodies: list[Body] = []
    apex = {
        "support_arm": "C",
        "support_rod": "C",
        "seat": "F",
        "seat_link": "F",
        "strut_lower": "J",
        "strut_upper": "J",
    }
    for link, parent, pivot, parent_origin in passive:
        joints.append(
            TreeJoint(
                f"{p}_{link}",
                "revolute",
                parent,
                f"{p}_{link}",
                vec(*(_p(pivot) - parent_origin)),
                y_axis,
            )
        )
        tip = _p(apex[link]) - _p(pivot)
        bodies.append(slender_rod(f"{p}_{link}", LINK_MASSES_KG[link], np.zeros(3), tip))
    frames = [
        TreeFrame(f"{p}_{link}_tip", f"{p}_{link}", vec(*(_p(apex[link]) - _p(pivot))))
        for link, _, pivot, _ in passive
    ]
    plane = (vec(1, 0, 0), vec(0, 0, 1))
    cuts = tuple(
        CutJoint(f"{p}_{a}_tip", f"{p}_{b}_tip", "planar_revolute", plane)
        for a, b in (
            ("support_arm", "support_rod"),
            ("seat", "seat_link"),
            ("strut_upper", "strut_lower"),
        )
    )
    sub = Submechanism(
        name, "knee_linkage", thigh, tuple(joints), tuple(frames), cuts, (p,), (p,), (spec.name,)
    )
    return sub, bodies
