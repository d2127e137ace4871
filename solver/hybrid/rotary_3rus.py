"""S2/S4/S5/S7, hips and ankles: the 3R2US almost-spherical parallel module.

After DFKI HyRoDyn's R3US2 family: a 6-coordinate virtual end-effector (translation
tx, ty, tz, then the tree abstraction's roll, pitch, yaw about the joint centre O), three
revolute motors, each driving two levers, and six rods with a U joint at the lever and a
spherical cut joint at +-d along the end-effector axes (d = 0.04 m hip, 0.035 m ankle).

Our layout is point-symmetric about O: motor i turns about an axis a_i through O and carries
two levers with tips A_i and -A_i; its rods end at +d e_i and -d e_i. With c the end-effector
translation, the two rods of motor i give |c + w_i| = |c - w_i| = L (w_i = R d e_i - A_i),
hence c . w_i = 0 for i = 1..3, so c = 0: the module is exactly spherical about O and the
tree abstraction's hip/ankle kinematics hold exactly, while Newton still resolves all 18
constraints (translation included). At the design orientation R0 (the centre of the Table II
box) w_i = L R0 e_(i+1) and a_i = R0 e_(i+2), which decouples the motors there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.hybrid import mirror
from solver.hybrid.body_inertia import ball, slender_rod
from solver.hybrid.spanning_tree import Body, CutJoint, Submechanism, TreeFrame, TreeJoint, vec
from solver.model.limits import actuators, joint_range


@dataclass(frozen=True)
class RotaryGeometry:
    """One 3R2US module: attachment radius ``d_m`` and rod length ``rod_length_m`` in m."""

    d_m: float
    rod_length_m: float


HIP_GEOMETRY = RotaryGeometry(d_m=0.04, rod_length_m=0.10)
ANKLE_GEOMETRY = RotaryGeometry(d_m=0.035, rod_length_m=0.08)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, float)
    skew = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew


def tree_axes(kind: str, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw axes of the tree abstraction for ``kind`` ("hip"/"ankle") and side."""
    s = mirror.side_sign(side)
    roll = np.array([s, 0.0, 0.0]) if kind == "hip" else np.array([-s, 0.0, 0.0])
    return roll, np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, s])


def design_rotation(kind: str, side: str) -> tuple[np.ndarray, np.ndarray]:
    """R0 (orientation at the Table II box centre, the motors' zero) and the centre angles."""
    centre = np.array(
        [
            (joint_range(f"{side}_{kind}_{a}").lower + joint_range(f"{side}_{kind}_{a}").upper) / 2
            for a in ("roll", "pitch", "yaw")
        ]
    )
    R = np.eye(3)
    for axis, angle in zip(tree_axes(kind, side), centre, strict=True):
        R = R @ _rotation(axis, angle)
    return R, centre


@dataclass(frozen=True)
class RotaryLayout:
    """Derived geometry in the root frame: motor axes (3x3), lever tips A_i (3x3), rods w_i.

    ``attach`` holds the end-effector-frame attachment point of each motor's first rod (the
    second is at minus it).
    """

    centre: np.ndarray
    motor_axes: np.ndarray
    lever_tips: np.ndarray
    rod_dirs: np.ndarray
    attach: np.ndarray
    d: float
    rod_length: float


def layout(kind: str, side: str, centre_m: np.ndarray, geometry: RotaryGeometry) -> RotaryLayout:
    """Motor axes, lever tips and rod directions at the design orientation.

    Written for the left leg; the right module is its mirror image, so that both legs read
    the same motor angles for the same independent-joint values.
    """
    R0, _ = design_rotation(kind, "left")
    e = np.eye(3)
    d, L = geometry.d_m, geometry.rod_length_m
    axes = np.array([R0 @ e[(i + 2) % 3] for i in range(3)])
    rods = np.array([R0 @ e[(i + 1) % 3] for i in range(3)])
    tips = np.array([R0 @ (d * e[i]) - L * rods[i] for i in range(3)])
    attach = d * e
    if side != "left":
        axes = np.array([mirror.revolute_axis(a, side) for a in axes])
        rods, tips, attach = (
            np.array([mirror.point(v, side) for v in m]) for m in (rods, tips, attach)
        )
    return RotaryLayout(np.asarray(centre_m, float), axes, tips, rods, attach, d, L)


def build_rotary(
    kind: str,
    side: str,
    name: str,
    root: str,
    end_effector: str,
    centre_m: np.ndarray,
    geometry: RotaryGeometry,
    mass_kg: float,
) -> tuple[Submechanism, list[Body], RotaryLayout]:
    """One hip or ankle module; ``mass_kg`` is spread over levers (1/2), rods (1/4), hub (1/4)."""
    lay = layout(kind, side, centre_m, geometry)
    p = f"{side}_{kind}"
    joints: list[TreeJoint] = []
    parent = root
    chain = [
        ("tx", "prismatic", (1.0, 0.0, 0.0)),
        ("ty", "prismatic", (0.0, 1.0, 0.0)),
        ("tz", "prismatic", (0.0, 0.0, 1.0)),
    ]
    chain += [
        (a, "revolute", tuple(v))
        for a, v in zip(("roll", "pitch", "yaw"), tree_axes(kind, side), strict=True)
    ]
    for index, (suffix, jkind, axis) in enumerate(chain):
        child = end_effector if suffix == "yaw" else f"{p}_{suffix}_link"
        origin = vec(*lay.centre) if index == 0 else vec(0, 0, 0)
        bound = 0.05 if jkind == "prismatic" else 2.0
        joints.append(
            TreeJoint(f"{p}_{suffix}", jkind, parent, child, origin, vec(*axis), -bound, bound)
        )
        parent = child
    bodies = [Body(f"{p}_{s}_link") for s in ("tx", "ty", "tz", "roll", "pitch")]
    specs = [a for a in actuators() if a.submechanism == name]
    frames, cuts = [], []
    L = lay.rod_length
    for i in range(3):
        lever = f"{p}_lever_{i + 1}"
        joints.append(
            TreeJoint(
                specs[i].name,
                "revolute",
                root,
                lever,
                vec(*lay.centre),
                vec(*lay.motor_axes[i]),
                specs[i].lower,
                specs[i].upper,
            )
        )
        tip = lay.lever_tips[i]
        bodies.append(slender_rod(lever, mass_kg / 6.0, -tip, tip))
        u2 = np.cross(lay.rod_dirs[i], lay.motor_axes[i])
        for sign, tag in ((1.0, "a"), (-1.0, "b")):
            rod = f"{p}_rod_{i + 1}{tag}"
            direction = sign * lay.rod_dirs[i]
            joints += [
                TreeJoint(
                    f"{rod}_u1",
                    "revolute",
                    lever,
                    f"{rod}_cross",
                    vec(*(sign * tip)),
                    vec(*lay.motor_axes[i]),
                ),
                TreeJoint(f"{rod}_u2", "revolute", f"{rod}_cross", rod, vec(0, 0, 0), vec(*u2)),
            ]
            bodies += [
                Body(f"{rod}_cross"),
                slender_rod(rod, mass_kg / 24.0, np.zeros(3), L * direction),
            ]
            ee_point = sign * lay.attach[i]
            frames += [
                TreeFrame(f"{rod}_tip", rod, vec(*(L * direction))),
                TreeFrame(f"{p}_attach_{i + 1}{tag}", end_effector, vec(*ee_point)),
            ]
            cuts.append(CutJoint(f"{rod}_tip", f"{p}_attach_{i + 1}{tag}", "spherical"))
    independent = tuple(f"{p}_{a}" for a in ("roll", "pitch", "yaw"))
    hub = ball(f"{p}_hub", mass_kg / 4.0, lay.d, np.zeros(3))
    sub = Submechanism(
        name,
        "3R2US",
        root,
        tuple(joints),
        tuple(frames),
        tuple(cuts),
        independent,
        tuple(s.name for s in specs),
        tuple(s.name for s in specs),
    )
    return sub, [*bodies, hub], lay


def motor_angles(lay: RotaryLayout, rotations: np.ndarray) -> np.ndarray:
    """Closed-form motor angles (rad) for a batch of end-effector rotations (N x 3 x 3).

    With c = 0, rod i closes when |R d e_i - Rot(a_i, theta) A_i| = L, i.e.
    B.A_par + cos(theta) B.A_perp + sin(theta) B.(a x A) = (|B|^2 + |A|^2 - L^2) / 2;
    the branch nearest zero is the assembled one. NaN where a rod cannot close.
    """
    out = np.empty((rotations.shape[0], 3))
    for i in range(3):
        a, A = lay.motor_axes[i], lay.lever_tips[i]
        B = rotations @ lay.attach[i]
        par = a * (a @ A)
        c0 = B @ par
        ca_, sa_ = B @ (A - par), B @ np.cross(a, A)
        rhs = (lay.d**2 + A @ A - lay.rod_length**2) / 2.0 - c0
        amplitude = np.hypot(ca_, sa_)
        phase = np.arctan2(sa_, ca_)
        with np.errstate(invalid="ignore"):
            spread = np.arccos(rhs / amplitude)
        branches = np.stack([phase + spread, phase - spread], axis=1)
        branches = (branches + np.pi) % (2 * np.pi) - np.pi
        out[:, i] = branches[np.arange(len(B)), np.argmin(np.abs(branches), axis=1)]
    return out


def rotations(kind: str, side: str, angles: np.ndarray) -> np.ndarray:
    """End-effector rotation matrices (N x 3 x 3) for roll, pitch, yaw rows (N x 3)."""
    out = np.broadcast_to(np.eye(3), (len(angles), 3, 3))
    for column, axis in enumerate(tree_axes(kind, side)):
        a = np.asarray(axis, float)
        skew = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        s, c = np.sin(angles[:, column]), np.cos(angles[:, column])
        R = np.eye(3) + s[:, None, None] * skew + (1.0 - c)[:, None, None] * (skew @ skew)
        out = out @ R
    return out
