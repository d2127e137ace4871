"""Python side of the compiled real-time cycle `hy_cycle` (`cycle_driver_c`).

`CompiledCycle` owns the two buffers the C works on (`cycle_tables.cycle_layout`): named
numpy views for every field, filled once with the spanning tree's placements, axes,
inertias, frames and the Table I/II limits; per call Python writes y, yd, ydd (and the base
and wrenches) into the views, calls `hy_cycle` once and reads the outputs in place. Nothing
is allocated per call. Not thread-safe: one instance per `HybridModel`.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pinocchio as pin

from solver.hybrid.cycle_tables import CycleLayout, cycle_layout

OK, INVALID, LOOP_CLOSURE, ACTUATOR, ASSEMBLY_MODE, NEAR_SINGULARITY = range(6)
CHECK_ACTUATORS, CHECK_MODE, DYNAMICS, FLOATING, REUSE = 1, 2, 4, 8, 16
_KINDS = {"free_flyer": 0, "revolute": 1, "prismatic": 2}
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind_and_axis(joint: pin.JointModel) -> tuple[int, tuple[float, float, float]]:
    """Driver kind (0 free flyer, 1 revolute, 2 prismatic) and the unit axis (joint frame)."""
    name = joint.shortname()
    if name == "JointModelFreeFlyer":
        return 0, (0.0, 0.0, 0.0)
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        kind = 1 if "Revolute" in name else 2
        return kind, tuple(float(v) for v in joint.extract().axis)
    if name[:-1] in ("JointModelR", "JointModelP"):
        return (1 if name[-2] == "R" else 2), _AXES[name[-1]]
    raise ValueError(f"the compiled RNEA has no joint type {name}")


class CompiledCycle:
    """The buffers and entry point of `hy_cycle` for one spanning-tree ``model``."""

    def __init__(self, library: Path, model: pin.Model):
        self.layout: CycleLayout = cycle_layout(model)
        doubles = CycleLayout.offsets(self.layout.doubles)
        ints = CycleLayout.offsets(self.layout.ints)
        self.state = np.zeros(sum(size for _, size in self.layout.doubles))
        self.index = np.zeros(sum(size for _, size in self.layout.ints), dtype=np.int32)
        self.f = {name: self.state[a : a + n] for name, (a, n) in doubles.items()}
        self.i = {name: self.index[a : a + n] for name, (a, n) in ints.items()}
        self._fill_model(model)
        entry = ctypes.CDLL(str(library)).hy_cycle
        entry.restype = ctypes.c_int
        entry.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
        self._entry = entry
        self._state_p = ctypes.c_void_p(self.state.ctypes.data)
        self._index_p = ctypes.c_void_p(self.index.ctypes.data)
        self.f["y_warm"][:] = np.inf  # the first call starts from the design configuration

    def _fill_model(self, model: pin.Model) -> None:
        f, i = self.f, self.i
        f["gravity"][:] = model.gravity.linear
        f["armature"][:] = model.armature
        for j in range(1, model.njoints):
            kind, axis = _joint_kind_and_axis(model.joints[j])
            i["parent"][j], i["kind"][j] = model.parents[j], kind
            i["idx_q"][j], i["idx_v"][j] = model.idx_qs[j], model.idx_vs[j]
            placement, inertia = model.jointPlacements[j], model.inertias[j]
            f["place_R"][9 * j : 9 * j + 9] = placement.rotation.flatten(order="F")
            f["place_p"][3 * j : 3 * j + 3] = placement.translation
            i["rotated"][j] = int(not np.array_equal(placement.rotation, np.eye(3)))
            f["axis"][3 * j : 3 * j + 3] = axis
            f["mass"][j] = inertia.mass
            f["com"][3 * j : 3 * j + 3] = inertia.lever
            f["inertia"][9 * j : 9 * j + 9] = inertia.inertia.flatten(order="F")
            f["inertia_nonzero"][j] = float(np.any(inertia.inertia != 0.0))
        for k, frame in enumerate(model.frames):
            i["frame_parent"][k] = frame.parentJoint
            f["frame_R"][9 * k : 9 * k + 9] = frame.placement.rotation.flatten(order="F")
            f["frame_p"][3 * k : 3 * k + 3] = frame.placement.translation

    def __call__(self, flags: int) -> int:
        """Run `hy_cycle` on the current buffers; returns its status code."""
        return self._entry(self._state_p, self._index_p, flags)

    def matrix(self, name: str, rows: int) -> np.ndarray:
        """Column-major field ``name`` as a (rows x cols) view."""
        field = self.f[name]
        return field.reshape((field.size // rows, rows)).T
