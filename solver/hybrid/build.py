"""Building the full hybrid model: assembly, compilation and the per-process shared copy.

`build_hybrid_model` assembles the spanning tree, compiles its CasADi functions to C once
per generated source (cached on disk, see `solver.hybrid.compiled`), loads them and shifts
the link CoMs so that the model's mass distribution matches the tree abstraction
(`solver.hybrid.mass_distribution`). `shared_hybrid_model` keeps one built model per model
identity in each process, since a build takes seconds.

The generated functions and C depend on the tree's kinematics only (a wearer changes masses,
CoMs and inertias, which the compiled cycle reads at run time), so a process generates them
once per kinematic structure (`kinematic_key`): a new wearer's build is the assembly, the
load and the CoM match, not the symbolic loop closures and their code generation.
"""

from __future__ import annotations

import hashlib
import threading
from pathlib import Path

from solver.cache import cache_dir
from solver.hybrid.assembly import assemble
from solver.hybrid.compiled import generate_source, load, load_or_rebuild_source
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
from solver.memo import Memo
from solver.model import ExoModel, build_model

# model identity -> its built model (each about 1 MB; a worker serves patient after patient)
_SHARED: Memo[str, HybridModel] = Memo(64)
# Held by whoever uses a shared model from a thread that may not be the process's only one
# (the API checks motions in its thread pool: solver.feasibility): a HybridModel keeps its
# warm start and last Jacobian in its buffers. Re-entrant, so nested analyses may take it.
SHARED_MODEL_LOCK = threading.RLock()
# wearer model identity -> the bare model of its geometry (whose build _SHARED keeps)
_BARE: Memo[str, ExoModel] = Memo(256)
# kinematic_key -> the functions and the library's whole C source generated from it
_GENERATED: Memo[str, tuple[HybridFunctions, str]] = Memo(8)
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
    return (tree, *_generate(exo, tree))


def _generate(exo: ExoModel, tree: SpanningTree) -> tuple[HybridFunctions, str]:
    model = to_pinocchio(to_urdf(tree))
    joint_order = tuple(model.names[2:])
    spine = layout(StewartGeometry(), exo.description.dimensions.spine_origin_m)
    functions = build_functions(tree, joint_order, spine)
    tables = cycle_source(tree, joint_order, functions, model, CYCLE_CONSTANTS)
    return functions, tables + ku_elimination_source(tree) + driver_source()


def kinematic_key(exo: ExoModel, tree: SpanningTree) -> str:
    """sha256 of what the generated functions and C depend on: the joints, frames, cuts and
    roles of every submechanism, the bodies' names and the spine's origin, the cycle's
    constants (`CYCLE_CONSTANTS`, as they are now) and the driver's C (read now); not the
    bodies' masses, CoMs or inertias, which the cycle reads at run time (tested: two wearers'
    sources are equal). The generator's Python is not in it: a process keeps what its code
    generated."""
    structure = (
        tree.root,
        tuple(body.name for body in tree.bodies),
        tree.submechanisms,
        tree.frames,
        exo.description.dimensions.spine_origin_m,
        tuple(sorted(CYCLE_CONSTANTS.items())),
        driver_source(),
    )
    return hashlib.sha256(repr(structure).encode()).hexdigest()


def _generated(exo: ExoModel, tree: SpanningTree) -> tuple[HybridFunctions, str]:
    """``tree``'s functions and library source, generated once per `kinematic_key`."""

    def generate_library() -> tuple[HybridFunctions, str]:
        functions, cycle = _generate(exo, tree)
        return functions, generate_source(functions.all) + cycle

    return _GENERATED.get(kinematic_key(exo, tree), generate_library)


def build_hybrid_model(exo: ExoModel | None = None, build_dir: Path | None = None) -> HybridModel:
    """Assemble, compile (once per generated source, cached in ``build_dir``) and load it."""
    exo = exo or build_model()
    tree = assemble(exo)
    functions, source = _generated(exo, tree)
    library, compiled = load_or_rebuild_source(
        source, build_dir or cache_dir("hybrid"), functions.called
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
    bare = _BARE.get(exo.identity, lambda: build_model(dimensions=exo.description.dimensions))
    return shared_hybrid_model(bare)  # through _SHARED: the one build of that identity


def shared_hybrid_model(exo: ExoModel) -> HybridModel:
    """The process's one `build_hybrid_model(exo)` per model identity (not thread-safe:
    a `HybridModel` keeps its warm start in its buffers; hold SHARED_MODEL_LOCK to use it
    from more than one thread)."""
    with SHARED_MODEL_LOCK:  # one build at a time: a second caller waits for the first's
        return _SHARED.get(exo.identity, lambda: build_hybrid_model(exo))
