"""Inverse dynamics in actuation space (paper Sec. II-C, "including inverse dynamics").

Spanning-tree inverse dynamics tau_q = RNEA(q, qd, qdd, f_ext) at (q, qd, qdd) from the
explicit constraints, projected onto the independent joints, tau_y = G^T tau_q, and mapped
to the actuators by virtual power, u . qd_act = tau_y . yd with qd_act = G_a yd:

    u = G_a^-T G^T tau_q = P tau_q.

Base: Pinocchio's free flyer (q: xyz + quaternion xyzw; v, a: linear then angular, in the
base frame). Contact wrenches: frame name -> 6D wrench (force N, torque Nm) acting on the
robot, expressed in that frame (LOCAL). The six base components of tau_q are the residual
base wrench, zero when the contact wrenches balance the motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.hybrid import realtime_cycle as cycle
from solver.hybrid.errors import InvalidInput
from solver.hybrid.hybrid_model import HybridModel
from solver.hybrid.input_checks import is_fast_vector as _fast
from solver.hybrid.input_checks import real_vector as _vector


@dataclass(frozen=True)
class ActuationForces:
    """Actuator forces/torques u (20, N or Nm, Table I order), tau_y (20), base residual (6)."""

    u: np.ndarray
    tau_independent: np.ndarray
    base_residual: np.ndarray


def actuation_inverse_dynamics_details(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: dict[str, object] | None = None,
) -> ActuationForces:
    """u, tau_y and the base residual for a floating-base motion (see module docstring)."""
    _floating_cycle(hybrid, base_q, base_v, base_a, y, yd, ydd, contact_wrenches)
    f = hybrid.cycle.f
    return ActuationForces(f["u"].copy(), f["tau_y"].copy(), f["tau"][:6].copy())


def actuation_inverse_dynamics(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: dict[str, object] | None = None,
) -> np.ndarray:
    """The 20 actuator forces/torques (N, Nm; Table I order) for a floating-base motion."""
    _floating_cycle(hybrid, base_q, base_v, base_a, y, yd, ydd, contact_wrenches)
    return hybrid.cycle.f["u"].copy()


def actuation_inverse_dynamics_fixed(
    hybrid: HybridModel, y: object, yd: object, ydd: object
) -> np.ndarray:
    """Actuator forces/torques with the pelvis fixed upright (gravity along -z of the pelvis).

    The 1 kHz variant: no contact, no base motion; one call of the compiled cycle.
    """
    hybrid.load_motion(y, yd, ydd)
    status = hybrid.cycle(_FIXED)
    if status:
        if status == cycle.INVALID:
            hybrid.diagnose_motion(y, yd, ydd)
        hybrid.raise_status(status)
    return hybrid.cycle.f["u"].copy()


_CHECKS = cycle.CHECK_ACTUATORS | cycle.CHECK_MODE
_FIXED = _CHECKS | cycle.DYNAMICS
_FLOATING = _CHECKS | cycle.DYNAMICS | cycle.FLOATING


def _floating_cycle(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: object,
) -> None:
    """One compiled cycle with the base motion and the wrenches; anything the fast path does
    not take (lists, unknown frames, NaN) goes through `_checked_cycle`, which raises."""
    f = hybrid.cycle.f
    if (
        _fast(base_q, 7)
        and _fast(base_v, 6)
        and _fast(base_a, 6)
        and _fast(y)
        and _fast(yd)
        and _fast(ydd)
        and _load_wrenches(hybrid, contact_wrenches)
    ):
        f["base_q"][:], f["base_v"][:], f["base_a"][:] = base_q, base_v, base_a
        f["y"][:], f["yd"][:], f["ydd"][:] = y, yd, ydd
        status = hybrid.cycle(_FLOATING)
        if status == cycle.OK:
            return
        if status != cycle.INVALID:
            hybrid.raise_status(status)
    _checked_cycle(hybrid, base_q, base_v, base_a, y, yd, ydd, contact_wrenches)


def _checked_cycle(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: object,
) -> None:
    """The same cycle with every check in Python, in the order of the errors: the base,
    y, yd, ydd, the resolution and its Table I and assembly-mode tests, then the wrenches."""
    f = hybrid.cycle.f
    base_q = _vector("base_q", base_q, 7)
    if abs(np.linalg.norm(base_q[3:]) - 1.0) > 1e-6:
        raise InvalidInput("base_q", "the quaternion (x, y, z, w) must have unit norm")
    f["base_v"][:] = _vector("base_v", base_v, 6)
    f["base_a"][:] = _vector("base_a", base_a, 6)
    f["base_q"][:] = base_q
    hybrid.tree_motion(y, yd, ydd)  # raises what the resolution raises
    hybrid.external_forces(contact_wrenches)  # raises what the wrenches raise
    wrenches = contact_wrenches or {}
    for k, (name, wrench) in enumerate(wrenches.items()):
        hybrid.cycle.i["wrench_frame"][k] = hybrid.frame_ids[name]
        f["wrench"][6 * k : 6 * k + 6] = _vector(f"contact_wrenches[{name!r}]", wrench, 6)
    hybrid.cycle.i["nwrench"][0] = len(wrenches)
    status = hybrid.cycle(cycle.DYNAMICS | cycle.FLOATING | cycle.REUSE)
    if status:
        hybrid.raise_status(status)


def _load_wrenches(hybrid: HybridModel, wrenches: object) -> bool:
    """Write the wrenches into the cycle's buffers if all are float64 (6,) arrays on known
    frames of a dict; False (nothing decided) for anything the Python checks must see."""
    index = hybrid.cycle.i
    if wrenches is None:
        index["nwrench"][0] = 0
        return True
    if type(wrenches) is not dict:
        return False
    rows, frames = hybrid.wrench_rows, hybrid.frame_ids
    for k, (name, wrench) in enumerate(wrenches.items()):
        frame = frames.get(name) if type(name) is str else None
        if frame is None or not _fast(wrench, 6):
            return False
        rows[k][:] = wrench
        index["wrench_frame"][k] = frame
    index["nwrench"][0] = len(wrenches)
    return True
