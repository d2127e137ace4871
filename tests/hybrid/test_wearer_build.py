"""A wearer's hybrid model reuses the library generated for its geometry (solver.hybrid.build).

The generated functions and C depend on the kinematics only, so `build_hybrid_model` keeps
them per `kinematic_key`; these tests pin that premise and check that a build from the kept
generation is the build from a fresh one.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from solver.hybrid import (
    HybridModel,
    actuation_inverse_dynamics,
    build_hybrid_model,
    sample_reachable,
)
from solver.hybrid import build as hybrid_build
from solver.hybrid.assembly import assemble
from solver.hybrid.compiled import generate_source
from solver.jobs import parse_wearer
from solver.model import build_model
from solver.model.description import Dimensions


def _wearer(height_m: float, mass_kg: float):
    return build_model(parse_wearer({"height_m": height_m, "body_mass_kg": mass_kg}))


def _library_source(exo) -> str:
    """The whole C of ``exo``'s library, generated afresh (the memo not asked)."""
    _, functions, cycle = hybrid_build.generate(exo)
    return generate_source(functions.all) + cycle


def test_wearers_share_the_generated_library_and_a_geometry_does_not(hybrid: HybridModel) -> None:
    """The memo's premise: two wearers' generated C is the bare model's (their inertias
    differ), and a longer thigh changes both the C and the key."""
    light, heavy = _wearer(1.62, 52.0), _wearer(1.92, 104.0)
    trees = [assemble(exo) for exo in (hybrid.exo, light, heavy)]
    assert trees[1].bodies != trees[2].bodies  # the wearers' masses reach the tree
    keys = {
        hybrid_build.kinematic_key(exo, tree)
        for exo, tree in zip((hybrid.exo, light, heavy), trees, strict=True)
    }
    assert len(keys) == 1
    sources = {_library_source(exo) for exo in (hybrid.exo, light, heavy)}
    assert len(sources) == 1
    longer = build_model(dimensions=replace(Dimensions(), thigh_length_m=0.44))
    longer_tree = assemble(longer)
    assert hybrid_build.kinematic_key(longer, longer_tree) not in keys
    assert _library_source(longer) not in sources


def test_a_wearers_build_from_the_kept_generation_is_a_fresh_build(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Built after another wearer (the generation kept) and with nothing kept: the same tree,
    library and actuator forces along reachable motions, floating base and sole wrenches."""
    build_hybrid_model(_wearer(1.70, 65.0))  # the geometry's generation is kept now
    calls: list[int] = []
    original = hybrid_build._generate
    monkeypatch.setattr(hybrid_build, "_generate", lambda *a: calls.append(1) or original(*a))
    exo = _wearer(1.81, 83.0)
    kept = build_hybrid_model(exo)
    assert calls == []  # nothing generated
    hybrid_build._GENERATED.clear()
    fresh = build_hybrid_model(exo)
    assert calls == [1]
    assert kept.tree == fresh.tree and kept.library == fresh.library
    assert kept.tree != hybrid.tree  # a wearer's inertias, not the bare model's
    rng = np.random.default_rng(11)
    base = (np.array([0.1, -0.05, 0.9, 0.0, 0.0, 0.0, 1.0]), rng.normal(size=6), rng.normal(size=6))
    wrenches = {"right_sole": np.array([5.0, -3.0, 400.0, 2.0, -1.0, 0.5])}
    for y in sample_reachable(exo, 20, seed=5, margin=1e-3):
        yd, ydd = rng.normal(size=20), rng.normal(size=20)
        forces = [
            actuation_inverse_dynamics(model, *base, y, yd, ydd, wrenches)
            for model in (kept, fresh)
        ]
        np.testing.assert_array_equal(forces[0], forces[1])
        np.testing.assert_array_equal(kept.actuator_positions(y), fresh.actuator_positions(y))


def test_the_key_covers_the_cycles_constants(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A constant compiled into the cycle (the K_u pivot ratio, say) is in the key: a build
    with another value never gets the kept generation of the first."""
    tree = assemble(hybrid.exo)
    key = hybrid_build.kinematic_key(hybrid.exo, tree)
    monkeypatch.setitem(hybrid_build.CYCLE_CONSTANTS, "HY_PIVOT_RATIO", 2.0)
    assert hybrid_build.kinematic_key(hybrid.exo, tree) != key
