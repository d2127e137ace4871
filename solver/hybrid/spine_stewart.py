"""S1, the spine: a 6-UPS Stewart platform resolved analytically (paper Sec. II-B).

Independent joints: the platform pose y = (x, y, z, roll, pitch, yaw) relative to the spine
origin o, composed as Trans(x, y, z) Rx(roll) Ry(pitch) Rz(yaw) (tree abstraction). Leg k
runs from a universal joint at a_k on the pelvis (axes u1, u2), through the linear actuator
(stroke s_k, Table I [0, 0.11] m, on top of a minimum length l_min), to a spherical cut joint
at b_k on the platform. Closed-form inverse kinematics:

    B_k = o + p + R b_k,   l_k = |B_k - a_k|,   s_k = l_k - l_min,
    n = (B_k - a_k) / l_k = sin(beta) u1 + cos(beta) (cos(alpha) n0 - sin(alpha) u2),

so alpha = atan2(-n.u2, n.n0), beta = atan2(n.u1, sqrt((n.u2)^2 + (n.n0)^2)). G and g are
the exact derivatives of these expressions (CasADi algorithmic differentiation), no iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from solver.hybrid.body_inertia import slender_rod
from solver.hybrid.spanning_tree import Body, CutJoint, Submechanism, TreeFrame, TreeJoint, vec
from solver.model.limits import SPINE_JOINTS, actuators

SPINE_NAME = "S1_spine"


@dataclass(frozen=True)
class StewartGeometry:
    """Hexapod parameters (m, degrees); reasoning in docs/hybrid-model.md.

    Base joints lie on a circle of ``base_radius_m`` a height ``height_m`` below the spine
    origin, at 120 j -+ ``base_half_angle_deg`` (j = 0, 1, 2); platform joints on a circle of
    ``platform_radius_m`` in the platform plane at 120 j -+ (60 - ``platform_half_angle_deg``)
    deg, leg 2j+1 running from the first of each pair to the first, leg 2j+2 from the second
    to the second (the legs of a pair splay apart). ``home_stroke_m`` is the stroke at y = 0.
    """

    base_radius_m: float = 0.12
    platform_radius_m: float = 0.08
    height_m: float = 0.20
    base_half_angle_deg: float = 20.0
    platform_half_angle_deg: float = 20.0
    home_stroke_m: float = 0.055


@dataclass(frozen=True)
class StewartLayout:
    """Derived joint positions: base a (6x3, pelvis frame), platform b (6x3), l_min (6)."""

    origin: np.ndarray
    base: np.ndarray
    platform: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    n0: np.ndarray
    min_length: np.ndarray


def layout(geometry: StewartGeometry, spine_origin_m: tuple[float, float, float]) -> StewartLayout:
    """Attachment points and U-joint axes of the six legs."""
    o = np.asarray(spine_origin_m, float)
    gb, gp = np.radians(geometry.base_half_angle_deg), np.radians(geometry.platform_half_angle_deg)
    base_angles, platform_angles = [], []
    for j in range(3):
        centre_b, centre_p = np.radians(120.0 * j), np.radians(120.0 * j + 60.0)
        base_angles += [centre_b - gb, centre_b + gb]
        # leg 2j+1 (base at +gb) goes to the next platform pair's near joint, leg 2j to the
        # previous pair's: the classic crossed hexapod, stiff in yaw
        platform_angles += [centre_p - np.radians(120.0) + gp, centre_p - gp]
    ring = lambda r, angles, z: np.array([[r * np.cos(t), r * np.sin(t), z] for t in angles])  # noqa: E731
    base = o + ring(geometry.base_radius_m, base_angles, -geometry.height_m)
    platform = ring(geometry.platform_radius_m, platform_angles, 0.0)
    legs = o + platform - base
    lengths = np.linalg.norm(legs, axis=1)
    n0 = legs / lengths[:, None]
    u1 = np.cross(n0, [0.0, 0.0, 1.0])
    u1 /= np.linalg.norm(u1, axis=1)[:, None]
    u2 = np.cross(n0, u1)
    return StewartLayout(o, base, platform, u1, u2, n0, lengths - geometry.home_stroke_m)


def build_spine(
    geometry: StewartGeometry, spine_origin_m: tuple[float, float, float], leg_mass_kg: float
) -> tuple[Submechanism, list[Body], StewartLayout]:
    """The spine submechanism: 6 virtual platform joints + 6 legs of U (2) + P (1) joints."""
    lay = layout(geometry, spine_origin_m)
    axes = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
    joints: list[TreeJoint] = []
    parent = "pelvis"
    for index, name in enumerate(SPINE_JOINTS):
        child = "backpack_link" if name == "spine_yaw" else f"{name}_link"
        kind = "prismatic" if index < 3 else "revolute"
        origin = vec(*lay.origin) if index == 0 else vec(0, 0, 0)
        joints.append(
            TreeJoint(
                name,
                kind,
                parent,
                child,
                origin,
                axes[name[-1]] if index < 3 else axes["xyz"[index - 3]],
                -2.0,
                2.0,
            )
        )
        parent = child
    specs = [a for a in actuators() if a.submechanism == SPINE_NAME]
    bodies: list[Body] = [Body(f"{name}_link") for name in SPINE_JOINTS[:-1]]
    frames, cuts = [], []
    for k in range(6):
        leg = f"spine_leg_{k + 1}"
        n0, lmin = lay.n0[k], lay.min_length[k]
        joints += [
            TreeJoint(
                f"{leg}_u1",
                "revolute",
                "pelvis",
                f"{leg}_cross",
                vec(*lay.base[k]),
                vec(*lay.u1[k]),
            ),
            TreeJoint(
                f"{leg}_u2",
                "revolute",
                f"{leg}_cross",
                f"{leg}_cylinder",
                vec(0, 0, 0),
                vec(*lay.u2[k]),
            ),
            TreeJoint(
                specs[k].name,
                "prismatic",
                f"{leg}_cylinder",
                f"{leg}_piston",
                vec(0, 0, 0),
                vec(*n0),
                specs[k].lower,
                specs[k].upper,
            ),
        ]
        bodies += [
            Body(f"{leg}_cross"),
            slender_rod(f"{leg}_cylinder", 0.6 * leg_mass_kg, 0.0 * n0, 0.6 * lmin * n0),
            slender_rod(f"{leg}_piston", 0.4 * leg_mass_kg, 0.5 * lmin * n0, lmin * n0),
        ]
        frames += [
            TreeFrame(f"{leg}_tip", f"{leg}_piston", vec(*(lmin * n0))),
            TreeFrame(f"spine_platform_{k + 1}", "backpack_link", vec(*lay.platform[k])),
        ]
        cuts.append(CutJoint(f"{leg}_tip", f"spine_platform_{k + 1}", "spherical"))
    sub = Submechanism(
        SPINE_NAME,
        "6UPS",
        "pelvis",
        tuple(joints),
        tuple(frames),
        tuple(cuts),
        SPINE_JOINTS,
        tuple(s.name for s in specs),
        tuple(s.name for s in specs),
    )
    return sub, bodies, lay


def _rotation_xyz(roll, pitch, yaw, lib=ca):
    """Rx(roll) Ry(pitch) Rz(yaw), for CasADi symbols or numpy arrays of shape (N,)."""
    cr, sr, cp, sp, cy, sy = (
        lib.cos(roll),
        lib.sin(roll),
        lib.cos(pitch),
        lib.sin(pitch),
        lib.cos(yaw),
        lib.sin(yaw),
    )
    return (
        (cp * cy, -cp * sy, sp),
        (sr * sp * cy + cr * sy, -sr * sp * sy + cr * cy, -sr * cp),
        (-cr * sp * cy + sr * sy, cr * sp * sy + sr * cy, cr * cp),
    )


def gamma_sx(lay: StewartLayout, y: ca.SX) -> ca.SX:
    """q = gamma(y) for the spine in closed form, local joint order (platform, then legs)."""
    R = _rotation_xyz(y[3], y[4], y[5])
    R = ca.vertcat(*(ca.horzcat(*row) for row in R))
    p = ca.DM(lay.origin) + y[0:3]
    out = [y[i] for i in range(6)]
    for k in range(6):
        leg = p + R @ ca.DM(lay.platform[k]) - ca.DM(lay.base[k])
        length = ca.norm_2(leg)
        n = leg / length
        n1, n2, n3 = (ca.dot(n, ca.DM(v[k])) for v in (lay.u1, lay.u2, lay.n0))
        out += [ca.atan2(-n2, n3), ca.atan2(n1, ca.sqrt(n2**2 + n3**2)), length - lay.min_length[k]]
    return ca.vertcat(*out)


def strokes(lay: StewartLayout, y: np.ndarray) -> np.ndarray:
    """Actuator strokes in m for a batch of platform poses ``y`` (N x 6), vectorised."""
    R = np.array(_rotation_xyz(y[:, 3], y[:, 4], y[:, 5], lib=np)).transpose(2, 0, 1)
    p = lay.origin + y[:, :3]
    tips = p[:, None, :] + np.einsum("nij,kj->nki", R, lay.platform)
    return np.linalg.norm(tips - lay.base[None], axis=2) - lay.min_length[None]


SPINE_MAX_CONDITION = 1000.0  # Frobenius condition number of the twist Jacobian, at most


def twist_jacobian(lay: StewartLayout, y: np.ndarray) -> np.ndarray:
    """Twist Jacobian J (N x 6 x 6) with rows [n_k, (R b_k) x n_k] for a batch of poses.

    ``J`` maps the platform twist (linear, angular; pelvis frame) to the leg rates; sign(det J)
    tells the assembly mode, det J = 0 is a singularity.
    """
    R = np.array(_rotation_xyz(y[:, 3], y[:, 4], y[:, 5], lib=np)).transpose(2, 0, 1)
    arms = np.einsum("nij,kj->nki", R, lay.platform)
    legs = lay.origin + y[:, None, :3] + arms - lay.base[None]
    n = legs / np.linalg.norm(legs, axis=2)[..., None]
    return np.concatenate([n, np.cross(arms, n)], axis=2)


def twist_jacobian_sx(lay: StewartLayout, y: ca.SX) -> ca.SX:
    """`twist_jacobian` of one pose as a CasADi expression (6 x 6)."""
    R = _rotation_xyz(y[3], y[4], y[5])
    R = ca.vertcat(*(ca.horzcat(*row) for row in R))
    rows = []
    for k in range(6):
        arm = R @ ca.DM(lay.platform[k])
        leg = ca.DM(lay.origin) + y[0:3] + arm - ca.DM(lay.base[k])
        n = leg / ca.norm_2(leg)
        rows.append(ca.horzcat(n.T, ca.cross(arm, n).T))
    return ca.vertcat(*rows)


def design_mode(lay: StewartLayout) -> float:
    """sign(det J) at the design pose y = 0: the assembly mode the platform is built in."""
    return float(np.sign(np.linalg.det(twist_jacobian(lay, np.zeros((1, 6)))[0])))


def assembly_measures(lay: StewartLayout, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """det J and the Frobenius condition number ||J||_F ||J^-1||_F for a batch of poses.

    The same two numbers the compiled resolution returns (`explicit_model`), so that
    reachability, sampling and resolution apply one test: sign(det J) equal to
    `design_mode` and condition at most `SPINE_MAX_CONDITION`.
    """
    J = twist_jacobian(lay, y)
    det = np.linalg.det(J)
    with np.errstate(divide="ignore", invalid="ignore"):
        condition = np.linalg.cond(J, "fro")
    return det, np.where(np.isfinite(condition), condition, np.inf)


def in_design_mode(lay: StewartLayout, y: np.ndarray) -> np.ndarray:
    """Mask of poses in the design assembly mode and away from singularities."""
    det, condition = assembly_measures(lay, y)
    return (np.sign(det) == design_mode(lay)) & (condition <= SPINE_MAX_CONDITION)
