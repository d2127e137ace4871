"""An outside tool with only Pinocchio, spanning_tree.urdf and closures.yaml checks the cuts.

Nothing from solver.hybrid is used except to export the files and to call resolve(y).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from solver.hybrid import HybridModel, export_model


def test_exported_files_let_pinocchio_verify_every_cut_joint(
    hybrid: HybridModel, samples: np.ndarray, tmp_path: Path
) -> None:
    export_model(hybrid, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {
        "tree.urdf",
        "spanning_tree.urdf",
        "closures.yaml",
    }
    closures = yaml.safe_load((tmp_path / "closures.yaml").read_text())
    model = pin.buildModelFromUrdf(str(tmp_path / "spanning_tree.urdf"), pin.JointModelFreeFlyer())
    data = model.createData()
    assert list(model.names[2:]) == closures["spanning_tree_joints"]
    assert closures["counts"] == {
        "spanning_tree_joints": 122,
        "constraints": 102,
        "independent": 20,
        "actuated": 20,
    }
    assert len(closures["submechanisms"]) == 7
    assert sum(c["constraints"] for s in closures["submechanisms"] for c in s["cut_joints"]) == 102
    for sub in closures["submechanisms"]:
        assert {"name", "type", "joints", "independent", "actuated", "cut_joints"} <= set(sub)
    tree = pin.buildModelFromUrdf(str(tmp_path / "tree.urdf"), pin.JointModelFreeFlyer())
    assert sorted(tree.names[2:]) == sorted(closures["independent"])
    # the armature, which URDF cannot carry, makes the loaded tree's inertia the model's
    armature = np.zeros(tree.nv)
    for name, value in closures["armature"]["joints"].items():
        armature[tree.joints[tree.getJointId(name)].idx_v] = value
    tree.armature = armature
    exo = hybrid.exo.model
    q_exo = pin.neutral(exo)
    q_tree = pin.neutral(tree)
    for name in closures["independent"]:  # the URDF parser orders sibling branches by name
        q_exo[exo.joints[exo.getJointId(name)].idx_q] = 0.05
        q_tree[tree.joints[tree.getJointId(name)].idx_q] = 0.05
    order = np.concatenate(
        [np.arange(6), [tree.joints[tree.getJointId(n)].idx_v for n in exo.names[2:]]]
    )
    tree_mass = pin.crba(tree, tree.createData(), q_tree)
    tree_mass = np.triu(tree_mass) + np.triu(tree_mass, 1).T
    exo_mass = pin.crba(exo, exo.createData(), q_exo)
    exo_mass = np.triu(exo_mass) + np.triu(exo_mass, 1).T
    assert np.allclose(tree_mass[np.ix_(order, order)], exo_mass, atol=1e-6)
    cuts = [
        (c["frame_a"], c["frame_b"]) for s in closures["submechanisms"] for c in s["cut_joints"]
    ]
    worst = 0.0
    for y in samples[:300]:
        q = hybrid.resolve(y).q
        pin.framesForwardKinematics(model, data, np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], q]))
        for a, b in cuts:
            gap = (
                data.oMf[model.getFrameId(a)].translation
                - data.oMf[model.getFrameId(b)].translation
            )
            worst = max(worst, float(np.linalg.norm(gap)))
        # the independent joints appear under their tree-abstraction names
        positions = [closures["spanning_tree_joints"].index(n) for n in closures["independent"]]
        assert np.allclose(q[positions], y)
    assert worst < 1e-9
