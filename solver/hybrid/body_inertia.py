"""Inertial parameters of the hybrid model's small bodies (rods, levers, hubs)."""

from __future__ import annotations

import numpy as np

from solver.hybrid.spanning_tree import Body, vec
from solver.model.inertia import Inertial


def slender_rod(name: str, mass_kg: float, start_m: np.ndarray, end_m: np.ndarray) -> Body:
    """A thin bar from ``start_m`` to ``end_m`` (body frame, m): I = m l^2 / 12 (1 - e e^T)."""
    start, end = np.asarray(start_m, float), np.asarray(end_m, float)
    length = float(np.linalg.norm(end - start))
    e = (end - start) / length
    inertia = mass_kg * length**2 / 12.0 * (np.eye(3) - np.outer(e, e))
    inertia += 1e-6 * mass_kg * np.eye(3)  # a real bar has a cross-section: keep I positive
    return Body(name, mass_kg, vec(*(start + end) / 2.0), tuple(inertia.ravel()))


def ball(name: str, mass_kg: float, radius_m: float, centre_m: np.ndarray) -> Body:
    """A solid ball of ``radius_m`` centred at ``centre_m`` (body frame): I = 2/5 m r^2."""
    inertia = 0.4 * mass_kg * radius_m**2 * np.eye(3)
    return Body(name, mass_kg, vec(*centre_m), tuple(inertia.ravel()))


def from_inertial(name: str, inertial: Inertial) -> Body:
    """A body with the inertial of a tree-abstraction link."""
    return Body(
        name,
        float(inertial.mass_kg),
        vec(*inertial.com_m),
        tuple(np.asarray(inertial.inertia_kgm2, float).ravel()),
    )


def combine(name: str, parts: list[Body]) -> Body:
    """Several bodies rigidly joined into one (parallel-axis theorem)."""
    inertials = [
        Inertial(p.mass_kg, np.array(p.com_m), p.inertia) for p in parts if p.mass_kg > 0.0
    ]
    total = inertials[0]
    for part in inertials[1:]:
        total = total.combined_with(part)
    return from_inertial(name, total)
