"""The full spanning tree: seven submechanisms in series on the pelvis (paper Fig. 3).

Order S1 spine, S2 right hip, S3 right knee, S4 right ankle, S5 left hip, S6 left knee,
S7 left ankle (Table I). The mass of every tree-abstraction link is spread over the real
bodies that replace it (`solver.hybrid.mass_distribution` then matches the CoM).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from solver.hybrid.body_inertia import ball, combine, from_inertial
from solver.hybrid.knee_linkage import LINK_MASSES_KG, SHANK_SIDE, THIGH_SIDE, build_knee
from solver.hybrid.rotary_3rus import ANKLE_GEOMETRY, HIP_GEOMETRY, build_rotary
from solver.hybrid.spanning_tree import Body, SpanningTree, TreeFrame, vec
from solver.hybrid.spine_stewart import StewartGeometry, build_spine
from solver.model import ExoModel
from solver.model.limits import LEG_SIDES

SPINE_LEG_SHARE = 0.4  # of the tree abstraction's virtual spine links' mass


def _scaled(body: Body, mass_kg: float) -> Body:
    """``body`` with its mass (and inertia, proportionally) reduced to ``mass_kg``."""
    factor = mass_kg / body.mass_kg
    return replace(body, mass_kg=mass_kg, inertia_kgm2=tuple(factor * v for v in body.inertia_kgm2))


def assemble(exo: ExoModel, stewart: StewartGeometry | None = None) -> SpanningTree:
    """Spanning tree of the full model with masses distributed (CoM not yet compensated)."""
    desc = exo.description
    dims = desc.dimensions
    mass = {link.name: link.inertial.mass_kg for link in desc.links}
    intermediates = sum(mass[f"spine_{a}_link"] for a in ("x", "y", "z", "roll", "pitch"))
    # the five virtual spine links' mass: 60 % in the six upper joint housings on the
    # platform (their centroid is the platform origin, where the tree links' CoMs are),
    # 40 % in the legs
    spine, bodies, lay = build_spine(
        stewart or StewartGeometry(), dims.spine_origin_m, SPINE_LEG_SHARE * intermediates / 6.0
    )
    housings = [
        ball("housing", (1.0 - SPINE_LEG_SHARE) * intermediates / 6.0, 0.015, b)
        for b in lay.platform
    ]
    subs = [spine]
    bodies += [
        from_inertial("pelvis", desc.link("pelvis").inertial),
        combine(
            "backpack_link",
            [from_inertial("backpack_link", desc.link("backpack_link").inertial), *housings],
        ),
    ]
    numbers = {"right": (2, 3, 4), "left": (5, 6, 7)}
    for side in LEG_SIDES:
        s = 1.0 if side == "left" else -1.0
        hip_n, knee_n, ankle_n = numbers[side]
        hip_mass = mass[f"{side}_hip_roll_link"] + mass[f"{side}_hip_pitch_link"]
        hip, hip_bodies, _ = build_rotary(
            "hip",
            side,
            f"S{hip_n}_{side}_hip",
            "pelvis",
            f"{side}_thigh",
            np.array([0.0, s * dims.hip_half_width_m, 0.0]),
            HIP_GEOMETRY,
            hip_mass,
        )
        knee, knee_bodies = build_knee(side, f"S{knee_n}_{side}_knee", dims.thigh_length_m)
        ankle_mass = mass[f"{side}_ankle_roll_link"] + mass[f"{side}_ankle_pitch_link"]
        ankle, ankle_bodies = build_rotary(
            "ankle",
            side,
            f"S{ankle_n}_{side}_ankle",
            f"{side}_shank",
            f"{side}_foot",
            np.array([0.0, 0.0, -dims.shank_length_m]),
            ANKLE_GEOMETRY,
            ankle_mass,
        )[:2]
        subs += [hip, knee, ankle]
        thigh = from_inertial(f"{side}_thigh", desc.link(f"{side}_thigh").inertial)
        thigh = _scaled(thigh, thigh.mass_kg - sum(LINK_MASSES_KG[k] for k in THIGH_SIDE))
        shank = from_inertial(f"{side}_shank", desc.link(f"{side}_shank").inertial)
        shank = _scaled(shank, shank.mass_kg - sum(LINK_MASSES_KG[k] for k in SHANK_SIDE))
        foot = from_inertial(f"{side}_foot", desc.link(f"{side}_foot").inertial)
        hip_hub = next(b for b in hip_bodies if b.name.endswith("_hub"))
        ankle_hub = next(b for b in ankle_bodies if b.name.endswith("_hub"))
        bodies += [b for b in hip_bodies + ankle_bodies if not b.name.endswith("_hub")]
        bodies += knee_bodies
        bodies += [
            combine(f"{side}_thigh", [thigh, hip_hub]),
            shank,
            combine(f"{side}_foot", [foot, ankle_hub]),
        ]
    frames = tuple(
        TreeFrame(j.child, j.parent, vec(*j.origin_m)) for j in desc.joints if j.type == "fixed"
    )
    return SpanningTree("pelvis", tuple(bodies), tuple(subs), frames)
