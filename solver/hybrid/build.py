"""Building the full hybrid model: assembly, compilation and the per-process shared copy.

`build_hybrid_model` assembles the spanning tree, compiles its CasADi functions to C once
per generated source (cached on disk, see `solver.hybrid.compiled`), loads them and shifts
the link CoMs so that the model's mass distribution matches the tree abstraction
(`solver.hybrid.mass_distribution`). `shared_hybrid_model` keeps one built model per model
identity in each process, since a build takes seconds.
"""

from __future__ import annotations

import threading
from pathlib import Path

from solver.cache import cache_dir
from solver.hybrid.assembly import assemble
from solver.hybrid.compiled import load, load_or_rebuild
from solver.hybrid.cycle_driver_c import driver_source
from solver.hybrid.cycle_tables import cycle_source
from solver.hybrid.explicit_model import HybridFunctions, build_functions
from solver.hybrid.hybrid_model import (
    MAX_ITERATIONS,
    RESIDUAL_TOLERANCE_M,
    WARM_START_RADIUS,
    HybridModel,
)
from solver.hybrid.ku_elimination import PIVOT_RATIO, ku_elimination_source
from solver.hybrid.mass_distribution import match_tree_abstraction
from solver.hybrid.spanning_tree import SpanningTree, to_pinocchio, to_urdf
from solver.hybrid.spine_stewart import SPINE_MAX_CONDITION, StewartGeometry, layout
from solver.model import ExoModel, build_model

_SHARED: dict[str, HybridModel] = {}
# Held by whoever uses a shared model from a thread that may not be the process's only one
# (the API checks motions in its thread pool: solver.feasibility): a HybridModel keeps its
# warm start and last Jacobian in its buffers. Re-entrant, so nested analyses may take it.
SHARED_MODEL_LOCK = threading.RLock()
# wearer model identity -> the shared model of its bare geometry (a reference, not a build)
_KINEMATIC: dict[str, HybridModel] = {}
MAX_KINEMATIC_ENTRIES = 256
CYCLE_CONSTANTS = {
    "HY_TOLERANCE": RESIDUAL_TOLERANCE_M,
    "HY_MAX_ITERATIONS": MAX_ITERATIONS,
    "HY_WARM_RADIUS": WARM_START_RADIUS,
    "HY_MAX_CONDITION": SPINE_MAX_CONDITION,
    "HY_PIVOT_RATIO": PIVOT_RATIO,
}


def generate(exo: ExoModel) -> tuple[SpanningTree, HybridFunctions, str]:
    """The spanning tree of ``exo``, its CasADi functions and the C of the real-time cycle
    (tables and driver) that is compiled with them."""
    tree = assemble(exo)
    model = to_pinocchio(to_urdf(tree))
    joint_order = tuple(model.names[2:])
    spine = layout(StewartGeometry(), exo.description.dimensions.spine_origin_m)
    functions = build_functions(tree, joint_order, spine)
    tables = cycle_source(tree, joint_order, functions, model, CYCLE_CONSTANTS)
    source = tables + ku_elimination_source(tree) + driver_source()
    return tree, functions, source


def build_hybrid_model(exo: ExoModel | None = None, build_dir: Path | None = None) -> HybridModel:
    """Assemble, compile (once per generated source, cached in ``build_dir``) and load it."""
    exo = exo or build_model()
    tree, functions, source = generate(exo)
    library, compiled = load_or_rebuild(
        functions.all, build_dir or cache_dir("hybrid"), source, functions.called
    )
    first = HybridModel(exo, tree, compiled, library)
    # the CoM shift changes inertias only, which the cycle reads at run time (CompiledCycle)
    matched = match_tree_abstraction(first)
    return HybridModel(exo, matched, load(library, functions.called), library)


def shared_kinematic_model(exo: ExoModel) -> HybridModel:
    """The shared hybrid model of ``exo``'s geometry without its wearer: actuator positions,
    velocities and Jacobians depend on the geometry only, so every wearer shares one build.

    Looked up by ``exo``'s identity (building the bare model to find it costs milliseconds,
    its URDF text included, and the feasibility analysis asks about 80 times per motion)."""
    with SHARED_MODEL_LOCK:
        known = _KINEMATIC.get(exo.identity)
        if known is None:
            known = shared_hybrid_model(build_model(dimensions=exo.description.dimensions))
            if len(_KINEMATIC) >= MAX_KINEMATIC_ENTRIES:
                _KINEMATIC.pop(next(iter(_KINEMATIC)))
            _KINEMATIC[exo.identity] = known
        return known


def shared_hybrid_model(exo: ExoModel) -> HybridModel:
    """The process's one `build_hybrid_model(exo)` per model identity (not thread-safe:
    a `HybridModel` keeps its warm start in its buffers; hold SHARED_MODEL_LOCK to use it
    from more than one thread)."""
    with SHARED_MODEL_LOCK:
        if exo.identity not in _SHARED:
            _SHARED[exo.identity] = build_hybrid_model(exo)
        return _SHARED[exo.identity]
