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

_SUBS = ("S1_spine", "S2_right_hip", "S3_right_knee", "S4_right_ankle", "S5_left_hip",
         "S6_left_knee", "S7_left_ankle")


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


def _spine_condition(exo: ExoModel, y: np.ndarray) -> np.ndarray:
    lay = spine_stewart.layout(spine_stewart.StewartGeometry(),
                               exo.description.dimensions.spine_origin_m)
    return spine_stewart.jacobian_condition(lay, y)


def _inside(sub: str, act: np.ndarray) -> np.ndarray:
    specs = [a for a in actuators() if a.submechanism == sub]
    lower, upper = np.array([s.lower for s in specs]), np.array([s.upper for s in specs])
    with np.errstate(invalid="ignore"):
        return np.all((act >= lower) & (act <= upper), axis=1)


def _box(indices: list[int]) -> tuple[np.ndarray, np.ndarray]:
    names = independent_joint_names()
    return (np.array([joint_range(names[i]).lower for i in indices]),
            np.array([joint_range(names[i]).upper for i in indices]))


def reachable_share(exo: ExoModel, samples: int = 200_000, seed: int = 0) -> dict[str, float]:
    """Monte-Carlo share of each submechanism's Table II box inside Table I, and the total."""
    rng = np.random.default_rng(seed)
    shares: dict[str, float] = {}
    for sub, idx in _blocks():
        lower, upper = _box(idx)
        y = rng.uniform(lower, upper, size=(samples, len(idx)))
        shares[sub] = float(np.mean(_inside(sub, actuator_image(exo, sub, y))))
        if sub == "S1_spine":
            inside = _inside(sub, actuator_image(exo, sub, y))
            well = _spine_condition(exo, y) < SPINE_MAX_CONDITION
            shares["S1_spine_well_conditioned"] = float(np.mean(inside & well))
    shares["total"] = float(np.prod([v for k, v in shares.items() if k.startswith("S")
                                     and not k.endswith("conditioned")]))
    return shares


SPINE_MAX_CONDITION = 200.0  # twist-Jacobian condition number a real platform works within


def sample_reachable(exo: ExoModel, count: int, seed: int = 0, margin: float = 0.0,
                     spine_max_condition: float | None = SPINE_MAX_CONDITION) -> np.ndarray:
    """``count`` uniform samples (count x 20) of the reachable part of the Table II box.

    ``margin`` shrinks the actuator ranges (m or rad) so samples stay strictly inside;
    ``spine_max_condition`` leaves out spine poses near a singularity (None keeps them).
    """
    rng = np.random.default_rng(seed)
    out = np.empty((count, 20))
    for sub, idx in _blocks():
        lower, upper = _box(idx)
        specs = [a for a in actuators() if a.submechanism == sub]
        a_lo = np.array([s.lower for s in specs]) + margin
        a_hi = np.array([s.upper for s in specs]) - margin
        found: list[np.ndarray] = []
        total = 0
        while total < count:
            y = rng.uniform(lower, upper, size=(max(4 * count, 10_000), len(idx)))
            act = actuator_image(exo, sub, y)
            with np.errstate(invalid="ignore"):
                keep = np.all((act >= a_lo) & (act <= a_hi), axis=1)
            if sub == "S1_spine" and spine_max_condition is not None:
                keep &= _spine_condition(exo, y) < spine_max_condition
            found.append(y[keep])
            total += int(keep.sum())
        out[:, idx] = np.concatenate(found)[:count]
    return out
