"""Shared fixtures: one compiled hybrid model and reachable samples for the whole suite."""

from __future__ import annotations

import numpy as np
import pytest

from solver.hybrid import HybridModel, build_hybrid_model, sample_reachable

SAMPLES = 1000


@pytest.fixture(scope="session")
def hybrid() -> HybridModel:
    return build_hybrid_model()


@pytest.fixture(scope="session")
def samples(hybrid: HybridModel) -> np.ndarray:
    """1,000 configurations inside the reachable part of Table II (1e-3 actuator margin)."""
    return sample_reachable(hybrid.exo, SAMPLES, seed=3, margin=1e-3)


@pytest.fixture(scope="session")
def resolved(hybrid: HybridModel, samples: np.ndarray) -> list[tuple]:
    """(y, yd, ydd, q, qd, qdd, G, g) at every sample, yd and ydd random."""
    rng = np.random.default_rng(4)
    out = []
    for y in samples:
        yd, ydd = rng.normal(size=20), rng.normal(size=20)
        r = hybrid.resolve(y, yd, ydd)
        G = hybrid.last_G.copy()
        g = r.qdd - G @ ydd
        out.append((y, yd, ydd, r.q, r.qd, r.qdd, G, g))
    return out
