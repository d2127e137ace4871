"""The stage cost terms (:mod:`solver.ocp.stages`) as CasADi expressions with symbolic targets.

Built on ``solver.symbolic`` (our spatial algebra, checked against Pinocchio); only the
composition into the paper's cost terms lives here. Each term kind has a fixed *slot* in a
stage's parameter vector (weight, target, scale), so one CasADi function per contact
configuration serves every interval and the transcription maps it over the knots.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.ocp.costs import Term
from solver.ocp.schedule import BOTH_FEET
from solver.symbolic import (
    center_of_mass_function,
    difference_function,
    frame_placement_function,
    frame_velocity_function,
    integrate_function,
)
from solver.symbolic.configuration import placement_log


class SymbolicModel:
    """CasADi functions of one exoskeleton model (SX), built once per problem."""

    def __init__(self, exo: ExoModel, frames: tuple[str, ...] = BOTH_FEET):
        model = exo.model
        self.nq, self.nv = model.nq, model.nv
        self.integrate = integrate_function(model)
        self.difference = difference_function(model)
        self.com = center_of_mass_function(model)
        self.placement = {name: frame_placement_function(model, name) for name in frames}
        self.velocity = {
            name: frame_velocity_function(model, name, pin.LOCAL_WORLD_ALIGNED) for name in frames
        }

    def com_position(self, q: ca.SX) -> ca.SX:
        """World CoM [m] at q."""
        zero = ca.DM.zeros(self.nv, 1)
        return self.com(q, zero, zero)[0]

    def placement_error(self, q: ca.SX, frame: str, rotation: ca.SX, position: ca.SX) -> ca.SX:
        """log6(target^-1 oMf(q)) [m, rad] for a target (rotation, position)."""
        r_frame, p_frame = self.placement[frame](q)
        return placement_log(rotation.T @ r_frame, rotation.T @ (p_frame - position))


@dataclass(frozen=True)
class Slot:
    """Where a term kind sits in a stage parameter vector: name, term kind, frame, size of
    its target (after the weight) and of its scale."""

    name: str
    kind: str
    frame: str | None
    target_size: int
    scale_size: int = 0

    @property
    def size(self) -> int:
        """Parameters used: weight, target, scale."""
        return 1 + self.target_size + self.scale_size


def slots(nq: int, nv: int) -> tuple[Slot, ...]:
    """The fixed slot layout of every stage (absent terms get weight 0)."""
    fixed = [
        Slot("com_run", "com", None, 3),
        Slot("com_end", "com", None, 3),
        Slot("torque", "torque", None, 0),
        Slot("posture", "state", None, nq + nv, 2 * nv),
        Slot("rest", "state", None, nq + nv, 2 * nv),
    ]
    for frame in BOTH_FEET:
        fixed += [
            Slot(f"foot_{frame}", "foot_translation", frame, 3),
            Slot(f"landing_{frame}", "foot_placement", frame, 12),
            Slot(f"landing_velocity_{frame}", "foot_velocity", frame, 6),
        ]
    return tuple(fixed)


def slot_name(term: Term) -> str:
    """The slot a stage term fills."""
    if term.kind == "com":
        return "com_run" if term.name == "com" else "com_end"
    if term.kind == "state":
        return "posture" if term.name == "posture" else "rest"
    if term.kind == "torque":
        return "torque"
    prefix = {
        "foot_translation": "foot",
        "foot_placement": "landing",
        "foot_velocity": "landing_velocity",
    }[term.kind]
    return f"{prefix}_{term.frame}"


def _target_vector(term: Term) -> NDArray[np.float64]:
    if term.kind == "torque":
        return np.zeros(0)
    if term.kind == "foot_placement":
        return np.concatenate([term.target.rotation.ravel(order="F"), term.target.translation])
    return np.asarray(term.target, dtype=float).ravel()


def slot_values(
    terms: tuple[Term, ...], layout: tuple[Slot, ...], neutral_x: NDArray
) -> NDArray[np.float64]:
    """Numeric parameter block of all slots for a stage's terms."""
    by_slot = {slot_name(term): term for term in terms}
    values = []
    for slot in layout:
        term = by_slot.get(slot.name)
        if term is None:
            default = neutral_x if slot.kind == "state" else np.zeros(slot.target_size)
            if slot.kind == "foot_placement":
                default = np.concatenate([np.eye(3).ravel(), np.zeros(3)])
            values += [np.zeros(1), default, np.zeros(slot.scale_size)]
            continue
        scale = term.scale if term.scale is not None else np.zeros(0)
        values += [np.array([term.weight]), _target_vector(term), scale]
    return np.concatenate(values)


def slot_cost(
    sym: SymbolicModel,
    layout: tuple[Slot, ...],
    params: ca.SX,
    q: ca.SX,
    v: ca.SX,
    tau: ca.SX | None,
) -> ca.SX:
    """sum over slots of 0.5 * weight * |r|^2 with symbolic weights and targets."""
    total = ca.SX(0.0)
    offset = 0
    for slot in layout:
        weight = params[offset]
        target = params[offset + 1 : offset + 1 + slot.target_size]
        scale = params[offset + 1 + slot.target_size : offset + slot.size]
        offset += slot.size
        if slot.kind == "torque":
            if tau is not None:
                total += 0.5 * weight * ca.sumsqr(tau)
            continue
        residual = _slot_residual(sym, slot, q, v, target)
        squares = residual**2 if slot.scale_size == 0 else scale * residual**2
        total += 0.5 * weight * ca.sum1(squares)
    return total


def _slot_residual(sym: SymbolicModel, slot: Slot, q: ca.SX, v: ca.SX, target: ca.SX) -> ca.SX:
    if slot.kind == "com":
        return sym.com_position(q) - target
    if slot.kind == "state":
        return ca.vertcat(sym.difference(target[: sym.nq], q), v - target[sym.nq :])
    if slot.kind == "foot_translation":
        return sym.placement[slot.frame](q)[1] - target
    if slot.kind == "foot_placement":
        return sym.placement_error(q, slot.frame, ca.reshape(target[:9], 3, 3), target[9:])
    return sym.velocity[slot.frame](q, v) - target
