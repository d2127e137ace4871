"""Where the wearer's segments sit on the exoskeleton links they are strapped to.

The wearer stands erect in the exoskeleton's zero posture with the hip joint centres on the
exoskeleton's hip axes (``Dimensions.wearer_leg_medial_offset_m`` medial to them). Segment
centres of mass follow de Leva (1996); positions are expressed in each exoskeleton link's
frame at zero joint positions. Strapping map (docs/model.md):

- lower trunk (pelvis)                   -> pelvis
- middle + upper trunk, head, both arms  -> backpack_link (the spine platform is strapped to
  the back, so the upper body moves with it)
- thigh, shank, foot                     -> thigh, shank, foot of the same side
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from solver.model.description import Description, Dimensions
from solver.model.inertia import Inertial, gyration_inertial
from solver.model.limits import LEG_SIDES
from solver.model.wearer import DE_LEVA_MALE, Wearer

SHOULDER_HALF_WIDTH_FRACTION = 0.105  # of stature; biacromial breadth ~0.21 H (Winter 2009)
TRUNK_FORWARD_OFFSET_M = 0.03  # wearer trunk axis ahead of the hip centres (exo is behind)
HEEL_BEHIND_ANKLE_FRACTION = 0.23  # of foot length: heel behind the ankle axis


def _segment(wearer: Wearer, name: str, com_m: np.ndarray) -> Inertial:
    row = DE_LEVA_MALE[name]
    return gyration_inertial(
        wearer.segment_mass_kg(name), wearer.segment_length_m(name), row.radii_fraction, com_m
    )


def _upper_body(wearer: Wearer, dims: Dimensions) -> Inertial:
    """Middle and upper trunk, head and arms, in the backpack link frame."""
    length = wearer.segment_length_m
    x = TRUNK_FORWARD_OFFSET_M
    z_omphalion = length("lower_trunk")
    z_xiphoid = z_omphalion + length("middle_trunk")
    z_suprasternale = z_xiphoid + length("upper_trunk")
    parts = [
        _segment(
            wearer,
            "middle_trunk",
            np.array(
                [
                    x,
                    0.0,
                    z_xiphoid - DE_LEVA_MALE["middle_trunk"].com_fraction * length("middle_trunk"),
                ]
            ),
        ),
        _segment(
            wearer,
            "upper_trunk",
            np.array(
                [
                    x,
                    0.0,
                    z_suprasternale
                    - DE_LEVA_MALE["upper_trunk"].com_fraction * length("upper_trunk"),
                ]
            ),
        ),
        _segment(
            wearer,
            "head",
            np.array(
                [
                    x,
                    0.0,
                    z_suprasternale + (1.0 - DE_LEVA_MALE["head"].com_fraction) * length("head"),
                ]
            ),
        ),
    ]
    shoulder_y = SHOULDER_HALF_WIDTH_FRACTION * wearer.height_m
    for sign in (1.0, -1.0):
        z = z_suprasternale
        for name in ("upper_arm", "forearm", "hand"):
            com_z = z - DE_LEVA_MALE[name].com_fraction * length(name)
            parts.append(_segment(wearer, name, np.array([x, sign * shoulder_y, com_z])))
            z -= length(name)
    body = parts[0]
    for part in parts[1:]:
        body = body.combined_with(part)
    spine_origin = np.asarray(dims.spine_origin_m)
    return Inertial(body.mass_kg, body.com_m - spine_origin, body.inertia_kgm2)


def _leg_segments(wearer: Wearer, dims: Dimensions, side: str) -> dict[str, Inertial]:
    """Thigh, shank and foot of one side, each in its exoskeleton link frame."""
    sign = 1.0 if side == "left" else -1.0
    y = -sign * dims.wearer_leg_medial_offset_m
    length = wearer.segment_length_m
    thigh_com_z = -DE_LEVA_MALE["thigh"].com_fraction * length("thigh")
    # The shank frame sits at the knee joint, thigh_length_m below the hip centre.
    shank_com_z = (
        -length("thigh")
        - DE_LEVA_MALE["shank"].com_fraction * length("shank")
        + dims.thigh_length_m
    )
    foot_length = length("foot")
    foot_com_x = (DE_LEVA_MALE["foot"].com_fraction - HEEL_BEHIND_ANKLE_FRACTION) * foot_length
    foot = DE_LEVA_MALE["foot"]
    sagittal, transverse, longitudinal = foot.radii_fraction
    # The foot's long axis is x: longitudinal about x, sagittal about y, transverse about z.
    foot_inertia = (
        wearer.segment_mass_kg("foot")
        * (foot_length * np.array([longitudinal, sagittal, transverse])) ** 2
    )
    return {
        f"{side}_thigh": _segment(wearer, "thigh", np.array([0.0, y, thigh_com_z])),
        f"{side}_shank": _segment(wearer, "shank", np.array([0.0, y, shank_com_z])),
        f"{side}_foot": Inertial(
            wearer.segment_mass_kg("foot"),
            np.array([foot_com_x, y, -0.5 * dims.ankle_height_m]),
            np.diag(foot_inertia),
        ),
    }


def wearer_inertials(wearer: Wearer, dims: Dimensions) -> dict[str, Inertial]:
    """Inertial of the wearer's segments per exoskeleton link they are strapped to."""
    lower_trunk_com = np.array(
        [
            TRUNK_FORWARD_OFFSET_M,
            0.0,
            (1.0 - DE_LEVA_MALE["lower_trunk"].com_fraction)
            * wearer.segment_length_m("lower_trunk"),
        ]
    )
    inertials = {
        "pelvis": _segment(wearer, "lower_trunk", lower_trunk_com),
        "backpack_link": _upper_body(wearer, dims),
    }
    for side in LEG_SIDES:
        inertials.update(_leg_segments(wearer, dims, side))
    return inertials


def with_wearer(description: Description, wearer: Wearer) -> Description:
    """The description with the wearer's segment inertias added to the links they load."""
    result = description
    for link_name, segment in wearer_inertials(wearer, description.dimensions).items():
        combined = result.link(link_name).inertial.combined_with(segment)
        result = result.with_link_inertial(link_name, combined)
    return replace(result, extra_mass_kg=wearer.body_mass_kg)
