"""Support polygon of the soles in contact and the margin of a point inside it."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model.robot import ExoModel


def sole_corners_m(exo: ExoModel, data: pin.Data, frame: str) -> NDArray[np.float64]:
    """World (x, y) of the four sole-plate corners of ``frame`` (4x2, m).

    ``data`` must hold frame placements for the configuration of interest
    (``pin.framesForwardKinematics``).
    """
    dims = exo.description.dimensions
    hx, hy = dims.sole_length_m / 2, dims.sole_width_m / 2
    placement = data.oMf[exo.frame_id(frame)]
    local = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    return (local @ placement.rotation.T + placement.translation)[:, :2]


def convex_hull(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Counter-clockwise convex hull of 2D points (Andrew's monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts)

    def half(sequence: list[tuple[float, float]]) -> list[tuple[float, float]]:
        chain: list[tuple[float, float]] = []
        for p in sequence:
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0:
                    break
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def support_polygon_m(
    exo: ExoModel, q: NDArray[np.float64], frames: Sequence[str]
) -> NDArray[np.float64]:
    """Counter-clockwise support polygon (k x 2, m) of the soles ``frames`` at ``q``."""
    data = exo.model.createData()
    pin.framesForwardKinematics(exo.model, data, q)
    corners = np.vstack([sole_corners_m(exo, data, frame) for frame in frames])
    return convex_hull(corners)


def margin_in_polygon_m(point_xy: NDArray[np.float64], polygon: NDArray[np.float64]) -> float:
    """Signed distance in m from ``point_xy`` to the polygon edges: > 0 inside, < 0 outside.

    For a convex counter-clockwise polygon, the margin is the smallest signed distance to the
    edge lines (inside) or minus the distance to the polygon (outside).
    """
    point = np.asarray(point_xy, dtype=float)[:2]
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # Outward normals of a CCW polygon; signed distance to each edge line, positive inside.
    inside = -np.einsum("ij,ij->i", point - polygon, normals)
    if np.all(inside >= 0.0):
        return float(inside.min())
    distances = []
    for start, edge in zip(polygon, edges, strict=True):
        t = np.clip(np.dot(point - start, edge) / np.dot(edge, edge), 0.0, 1.0)
        distances.append(np.linalg.norm(point - (start + t * edge)))
    return -float(min(distances))
