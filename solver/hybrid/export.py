"""Export of the full model for outside tools: tree.urdf, spanning_tree.urdf, closures.yaml.

closures.yaml lists the spanning-tree joint order of spanning_tree.urdf (the order of
`HybridModel.resolve`), the independent joints (tree-abstraction order), the actuated joints
(Table I order, with the actuator names) and every submechanism with its joints, its
independent and actuated joints and its cut joints, each as the pair of URDF frames that must
coincide and the constraint type (spherical: 3D translation; planar_revolute: translation in
the loop plane, given as two unit vectors in the frame of the submechanism's root link), and
the independent joints' armature, which URDF cannot carry.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from solver.hybrid.build import build_hybrid_model
from solver.hybrid.hybrid_model import HybridModel
from solver.model import ExoModel


def closures(hybrid: HybridModel) -> dict[str, Any]:
    """The content of closures.yaml as plain data."""
    subs = []
    for sub in hybrid.submechanisms:
        cuts = []
        for cut in sub.cuts:
            entry: dict[str, Any] = {
                "frame_a": cut.frame_a,
                "frame_b": cut.frame_b,
                "type": cut.kind,
                "constraints": cut.size,
            }
            if cut.plane:
                entry["plane_axes_in_root"] = [list(axis) for axis in cut.plane]
            cuts.append(entry)
        subs.append(
            {
                "name": sub.name,
                "type": sub.kind,
                "root_link": sub.root,
                "joints": list(sub.joint_names),
                "independent": list(sub.independent),
                "actuated": list(sub.actuated),
                "actuator_names": list(sub.actuator_names),
                "constraints": sub.constraint_count,
                "cut_joints": cuts,
            }
        )
    actuated = [j for sub in hybrid.submechanisms for j in sub.actuated]
    return {
        "model": "recupera_reha_hybrid",
        "units": {"length": "m", "angle": "rad"},
        "floating_base": "root_joint (free flyer added on loading, as for tree.urdf)",
        "spanning_tree_joints": list(hybrid.joint_names),
        "independent": list(hybrid.independent_names),
        "actuated": actuated,
        "actuator_names": list(hybrid.actuator_names),
        "counts": hybrid.counts(),
        # URDF has no field for it: set it as model.armature after loading either URDF
        "armature": {
            "about": "the drives' reflected inertia lumped at the independent joints "
            "(kg for prismatic, kg m^2 for revolute), solver/model/drives.py",
            "joints": {
                name: float(hybrid.exo.model.armature[hybrid.exo.joint_v_index(name)])
                for name in hybrid.independent_names
            },
        },
        "submechanisms": subs,
    }


def export_model(hybrid: HybridModel, out_dir: Path) -> list[Path]:
    """Write tree.urdf, spanning_tree.urdf and closures.yaml into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        "tree.urdf": hybrid.exo.urdf,
        "spanning_tree.urdf": hybrid.urdf,
        "closures.yaml": yaml.safe_dump(closures(hybrid), sort_keys=False),
    }
    paths = []
    for name, text in files.items():
        path = out_dir / name
        path.write_text(text)
        paths.append(path)
    return paths


def export_files(out_dir: Path, exo: ExoModel | None = None) -> list[Path]:
    """Build the hybrid model of ``exo`` (default: no wearer) and export it to ``out_dir``."""
    return export_model(build_hybrid_model(exo), out_dir)
