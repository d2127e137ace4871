"""The stage cost terms (:mod:`solver.ocp.stages`) as CasADi expressions.

Built on ``solver.symbolic`` (our spatial algebra checked against Pinocchio); only the
composition into the paper's cost terms lives here.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.model import ExoModel
from solver.ocp.costs import Term
from solver.symbolic import (
    center_of_mass_function,
    difference_function,
    frame_placement_function,
    frame_velocity_function,
    integrate_function,
)
from solver.symbolic.configuration import placement_log


class SymbolicModel:
    """CasADi functions of one exoskeleton model, built once per problem."""

    def __init__(self, exo: ExoModel, frames: tuple[str, ...]):
        model = exo.model
        self.nq, self.nv = model.nq, model.nv
        self.integrate = integrate_function(model)
        self.difference = difference_function(model)
        self.com = center_of_mass_function(model)
        self.placement = {name: frame_placement_function(model, name) for name in frames}
        self.velocity = {name: frame_velocity_function(model, name, pin.LOCAL_WORLD_ALIGNED)
                         for name in frames}

    def com_position(self, q: ca.MX) -> ca.MX:
        """World CoM [m] at q."""
        zero = ca.DM.zeros(self.nv, 1)
        return self.com(q, zero, zero)[0]

    def placement_error(self, q: ca.MX, frame: str, target: pin.SE3) -> ca.MX:
        """log6(target^-1 oMf(q)) [m, rad], Crocoddyl's frame-placement residual."""
        rotation, position = self.placement[frame](q)
        r_target = ca.DM(target.rotation)
        return placement_log(r_target.T @ rotation,
                             r_target.T @ (position - ca.DM(target.translation)))

    def residual(self, term: Term, q: ca.MX, v: ca.MX, tau: ca.MX | None) -> ca.MX:
        """Residual r of a term (see :class:`solver.ocp.costs.Term`)."""
        if term.kind == "com":
            return self.com_position(q) - ca.DM(term.target)
        if term.kind == "torque":
            return tau
        if term.kind == "state":
            target = np.asarray(term.target)
            error = ca.vertcat(self.difference(ca.DM(target[: self.nq]), q),
                               v - ca.DM(target[self.nq:]))
            return ca.DM(np.sqrt(term.scale)) * error
        if term.kind == "foot_translation":
            return self.placement[term.frame](q)[1] - ca.DM(term.target)
        if term.kind == "foot_placement":
            return self.placement_error(q, term.frame, term.target)
        return self.velocity[term.frame](q, v) - ca.DM(term.target)

    def cost(self, terms: tuple[Term, ...], q: ca.MX, v: ca.MX, tau: ca.MX | None) -> ca.MX:
        """sum 0.5 * weight * |r|^2 over terms."""
        total = ca.MX(0.0)
        for term in terms:
            r = self.residual(term, q, v, tau)
            total += 0.5 * term.weight * ca.sumsqr(r)
        return total
