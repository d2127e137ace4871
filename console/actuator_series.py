"""Actuator-space series of a trajectory for the review page's plots.

The 20 actuator positions (paper Table I order) at every node, through the full hybrid
model (``solver.ocp.validation.actuator_checks.actuator_positions``: the loops closed node by
node), downsampled like the joint-space series. A node the full model refuses is ``None``.
"""

from __future__ import annotations

import math
import threading
from typing import Any

_LOCK = threading.Lock()  # the shared HybridModel keeps a warm start: one caller at a time
MAX_POINTS = 200


def actuator_series(
    trajectory_file: bytes, wearer: dict[str, float] | None, points: int = MAX_POINTS
) -> dict[str, Any]:
    """``{"series": {"t": [...], NAME: [...]}, "limits": {NAME: [lower, upper]},
    "units": {NAME: "m" | "rad"}}`` of a trajectory file (m for linear, rad for rotary).

    Raises solver.errors.InvalidTrajectoryFile for bytes that are no trajectory file and
    solver.model.errors.ModelError for a wearer outside the model's range.
    """
    from solver.model import actuators, build_model
    from solver.model.wearer import Wearer
    from solver.ocp.validation.actuator_checks import actuator_positions
    from solver.trajectory import from_bytes

    trajectory = from_bytes(trajectory_file)
    exo = build_model(Wearer(**wearer) if wearer else None)
    with _LOCK:
        positions, names = actuator_positions(exo, trajectory)
    step = max(1, math.ceil(len(trajectory.time_s) / points))
    series: dict[str, list[float | None]] = {"t": trajectory.time_s[::step].tolist()}
    for i, name in enumerate(names):
        series[name] = [None if math.isnan(v) else v for v in positions[::step, i].tolist()]
    specs = {spec.name: spec for spec in actuators()}
    return {
        "series": series,
        "limits": {name: [specs[name].lower, specs[name].upper] for name in names},
        "units": {name: "m" if specs[name].kind == "linear" else "rad" for name in names},
    }
