"""The joint groups comfort limits are set for: spine, hip, knee, ankle (both legs alike)."""

from __future__ import annotations

JOINT_GROUPS: tuple[str, ...] = ("spine", "hip", "knee", "ankle")


def joint_group(joint_name: str) -> str:
    """Group of an independent joint (``left_hip_roll`` -> ``hip``, ``spine_x`` -> ``spine``)."""
    for group in JOINT_GROUPS:
        if group in joint_name:
            return group
    raise KeyError(f"joint {joint_name!r} belongs to no group of {JOINT_GROUPS}")
