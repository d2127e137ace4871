"""Building the full hybrid model: assembly, compilation and the per-process shared copy.

`build_hybrid_model` assembles the spanning tree, compiles its CasADi functions to C once
per generated source (cached on disk, see `solver.hybrid.compiled`), loads them and shifts
the link CoMs so that the model's mass distribution matches the tree abstraction
(`solver.hybrid.mass_distribution`). `shared_hybrid_model` keeps one built model per model
identity in each process, since a build takes seconds.
"""

from __future__ import annotations

from pathlib import Path

from solver.cache import cache_dir
from solver.hybrid.assembly import assemble
from solver.hybrid.compiled import load, load_or_rebuild
from solver.hybrid.explicit_model import build_functions
from solver.hybrid.hybrid_model import HybridModel
from solver.hybrid.mass_distribution import match_tree_abstraction
from solver.hybrid.spanning_tree import to_pinocchio, to_urdf
from solver.hybrid.spine_stewart import StewartGeometry, layout
from solver.model import ExoModel, build_model

_SHARED: dict[str, HybridModel] = {}


def build_hybrid_model(exo: ExoModel | None = None, build_dir: Path | None = None) -> HybridModel:
    """Assemble, compile (once per generated source, cached in ``build_dir``) and load it."""
    exo = exo or build_model()
    tree = assemble(exo)
    joint_order = tuple(to_pinocchio(to_urdf(tree)).names[2:])
    spine = layout(StewartGeometry(), exo.description.dimensions.spine_origin_m)
    functions = build_functions(tree, joint_order, spine)
    library, compiled = load_or_rebuild(functions, build_dir or cache_dir("hybrid"))
    first = HybridModel(exo, tree, compiled, library)
    matched = match_tree_abstraction(first)
    return HybridModel(exo, matched, load(library, functions), library)


def shared_kinematic_model(exo: ExoModel) -> HybridModel:
    """The shared hybrid model of ``exo``'s geometry without its wearer: actuator positions,
    velocities and Jacobians depend on the geometry only, so every wearer shares one build."""
    return shared_hybrid_model(build_model(dimensions=exo.description.dimensions))


def shared_hybrid_model(exo: ExoModel) -> HybridModel:
    """The process's one `build_hybrid_model(exo)` per model identity (not thread-safe:
    a `HybridModel` keeps its warm start in its buffers)."""
    if exo.identity not in _SHARED:
        _SHARED[exo.identity] = build_hybrid_model(exo)
    return _SHARED[exo.identity]
