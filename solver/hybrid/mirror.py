"""Left/right mirror of leg geometry through the sagittal plane (y -> -y).

Points and prismatic axes reflect as vectors; revolute axes reflect as pseudo-vectors and
flip sign, so that a positive joint value is the same anatomical motion on both legs
(the convention of the tree abstraction, solver/model/description.py).
"""

from __future__ import annotations

import numpy as np

_M = np.diag([1.0, -1.0, 1.0])


def side_sign(side: str) -> float:
    """+1 for the left leg (the side the geometry is written for), -1 for the right leg."""
    return 1.0 if side == "left" else -1.0


def point(p: np.ndarray, side: str) -> np.ndarray:
    """A point of the left-leg design placed on ``side``, in m."""
    return np.asarray(p, dtype=float) if side == "left" else _M @ p


def revolute_axis(a: np.ndarray, side: str) -> np.ndarray:
    """A revolute axis of the left-leg design placed on ``side``."""
    return np.asarray(a, dtype=float) if side == "left" else -(_M @ a)
