"""Mass and CoM of the full model at gamma(y) against the tree abstraction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from solver.hybrid import HybridModel

COM_TOLERANCE_M = 1e-3  # the knee linkages and Stewart legs move 0.9 kg off the tree links


def test_total_mass_matches(hybrid: HybridModel) -> None:
    assert abs(pin.computeTotalMass(hybrid.model) - pin.computeTotalMass(hybrid.exo.model)) < 1e-9


def test_com_matches_tree_abstraction(hybrid: HybridModel, resolved: list[tuple]) -> None:
    exo = hybrid.exo
    tree_data, hybrid_data = exo.model.createData(), hybrid.model.createData()
    worst = 0.0
    for y, _, _, q, *_ in resolved:
        q_tree = pin.neutral(exo.model)
        q_tree[7:] = y
        com_tree = pin.centerOfMass(exo.model, tree_data, q_tree)
        com_hybrid = pin.centerOfMass(
            hybrid.model, hybrid_data, np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], q])
        )
        worst = max(worst, np.linalg.norm(com_tree - com_hybrid))
    print(f"worst CoM difference {worst * 1e3:.3f} mm")
    assert worst < COM_TOLERANCE_M


def test_feet_and_backpack_match_tree_abstraction(
    hybrid: HybridModel, resolved: list[tuple]
) -> None:
    exo = hybrid.exo
    tree_data, hybrid_data = exo.model.createData(), hybrid.model.createData()
    for y, _, _, q, *_ in resolved[:200]:
        q_tree = pin.neutral(exo.model)
        q_tree[7:] = y
        pin.framesForwardKinematics(exo.model, tree_data, q_tree)
        pin.framesForwardKinematics(
            hybrid.model, hybrid_data, np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], q])
        )
        for frame in ("right_sole", "left_sole", "backpack"):
            a = tree_data.oMf[exo.model.getFrameId(frame)]
            b = hybrid_data.oMf[hybrid.model.getFrameId(frame)]
            assert np.allclose(a.homogeneous, b.homogeneous, atol=1e-9)
