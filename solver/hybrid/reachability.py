"""Which part of the Table II box the actuators (Table I) reach, and samples inside it.

The seven submechanisms are independent, so the reachable set is the product of their
reachable sets and its share of the 20-D box is the product of the per-submechanism shares.
Closed-form actuator images make this cheap: Stewart leg lengths for the spine, the
point-symmetric 3R2US motor angles for hips and ankles; the knee is its own actuator.
"""

from __future__ import annotations

import numpy as np

from solver.hybrid import rotary_3rus, spine_stewart
from solver.model import ExoModel
from solver.model.limits import actuators, independent_joint_names, joint_range

_SUBS = (
    "S1_spine",
    "S2_right_hip",
    "S3_right_knee",
    "S4_right_ankle",
    "S5_left_hip",
    "S6_left_knee",
    "S7_left_ankle",
)


def _blocks() -> list[tuple[str, list[int]]]:
    names = independent_joint_names()
    blocks, start = [], 0
    for sub in _SUBS:
        size = 6 if sub == "S1_spine" else 1 if "knee" in sub else 3
        blocks.append((sub, list(range(start, start + size))))
        start += size
    assert [names[i] for _, idx in blocks for i in idx] == list(names)
    return blocks


def actuator_image(exo: ExoModel, sub: str, y: np.ndarray) -> np.ndarray:
    """Actuator positions (N x k) of a batch of one submechanism's independent joints."""
    dims = exo.description.dimensions
    if sub == "S1_spine":
        lay = spine_stewart.layout(spine_stewart.StewartGeometry(), dims.spine_origin_m)
        return spine_stewart.strokes(lay, y)
    if "knee" in sub:
        return y.copy()
    side, kind = sub.split("_")[1:]
    geometry = rotary_3rus.HIP_GEOMETRY if kind == "hip" else rotary_3rus.ANKLE_GEOMETRY
    lay = rotary_3rus.layout(kind, side, np.zeros(3), geometry)
    return rotary_3rus.motor_angles(lay, rotary_3rus.rotations(kind, side, y))


def reachable_mask(exo: ExoModel, sub: str, y: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Which rows of ``y`` (N x k, one submechanism) the built robot can take.

    Every actuator inside Table I shrunk by ``margin`` (m or rad), and for the spine the test
    `HybridModel.resolve` applies: the design assembly mode and a twist-Jacobian condition
    at most SPINE_MAX_CONDITION (`spine_stewart.in_design_mode`).
    """
    specs = [a for a in actuators() if a.submechanism == sub]
    lower = np.array([s.lower for s in specs]) + margin
    upper = np.array([s.upper for s in specs]) - margin
    act = actuator_image(exo, sub, y)
    with np.errstate(invalid="ignore"):
        keep = np.all((act >= lower) & (act <= upper), axis=1)
    if sub == "S1_spine":
        lay = spine_stewart.layout(
            spine_stewart.StewartGeometry(), exo.description.dimensions.spine_origin_m
        )
        keep &= spine_stewart.in_design_mode(lay, y)
    return keep


def _box(indices: list[int]) -> tuple[np.ndarray, np.ndarray]:
    names = independent_joint_names()
    return (
        np.array([joint_range(names[i]).lower for i in indices]),
        np.array([joint_range(names[i]).upper for i in indices]),
    )


def reachable_share(exo: ExoModel, samples: int = 200_000, seed: int = 0) -> dict[str, float]:
    """Monte-Carlo share of each submechanism's Table II box it reaches, and the total.

    Reached means `reachable_mask`: actuators inside Table I and, for the spine, the design
    assembly mode away from singularities. ``S1_spine_strokes_only`` is the spine share by
    actuator ranges alone, for comparison.
    """
    rng = np.random.default_rng(seed)
    shares: dict[str, float] = {}
    for sub, idx in _blocks():
        lower, upper = _box(idx)
        y = rng.uniform(lower, upper, size=(samples, len(idx)))
        shares[sub] = float(np.mean(reachable_mask(exo, sub, y)))
        if sub == "S1_spine":
            specs = [a for a in actuators() if a.submechanism == sub]
            act = actuator_image(exo, sub, y)
            with np.errstate(invalid="ignore"):
                strokes = np.all(
                    (act >= [s.lower for s in specs]) & (act <= [s.upper for s in specs]), axis=1
                )
            shares["S1_spine_strokes_only"] = float(np.mean(strokes))
    shares["total"] = float(np.prod([shares[sub] for sub in _SUBS]))
    return shares


def sample_reachable(exo: ExoModel, count: int, seed: int = 0, margin: float = 0.0) -> np.ndarray:
    """``count`` uniform samples (count x 20) of the reachable part of the Table II box.

    Reachable as in `reachable_mask`; ``margin`` shrinks the actuator ranges (m or rad) so
    samples stay strictly inside.
    """
    rng = np.random.default_rng(seed)
    out = np.empty((count, 20))
    for sub, idx in _blocks():
        lower, upper = _box(idx)
        found: list[np.ndarray] = []
        total = 0
        while total < count:
            y = rng.uniform(lower, upper, size=(max(4 * count, 10_000), len(idx)))
            keep = reachable_mask(exo, sub, y, margin)
            found.append(y[keep])
            total += int(keep.sum())
        out[:, idx] = np.concatenate(found)[:count]
    return out
