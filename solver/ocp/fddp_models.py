"""Crocoddyl models of a motion for the Box-FDDP backend (the paper's solver, Sec. III-B).

Each stage becomes an Euler-integrated contact forward-dynamics action model (eq. (5), 6D
sole contacts, Baumgarte velocity gain ``CONTACT_GAINS``); the torque boxes are the model's
effort limits (Box-FDDP); joint ranges and velocities, the friction/CoP cone and the CoM box
of a static swing are quadratic barriers, since DDP takes no hard state constraints.
:func:`build_shooting_problem` is what :mod:`solver.ocp.fddp_backend` solves.
"""

from __future__ import annotations

import crocoddyl
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.model.harness import Harness, HarnessForce
from solver.ocp.costs import FINAL_SPEED_BOUND, Term
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import Stage, sole_placements, stages, terminal_terms
from solver.ocp.targets import RANGE_MARGIN

CONTACT_GAINS = np.array([400.0, 25.0])  # Baumgarte (position [1/s^2], velocity [1/s])
UNBOUNDED = 1e5  # stand-in for an infinite barrier bound
BARRIER_RANGE_MARGIN = RANGE_MARGIN / 4  # fraction of a joint range kept off by the barrier
VELOCITY_SHRINK = 0.95  # fraction of the velocity limit the barrier allows
CONE_FACETS = 4
# The barriers are soft: each is set this far inside the limit the validation checks, so the
# little a barrier bends stays within the limit (docs/ocp.md, "Margins").
COP_INSET_M = 0.006  # beyond the CoP margin
FRICTION_INSET = 0.9  # of the friction share
FORCE_INSET_N = 3.0  # above a normal-force lower bound, below a ramp's upper bound
FLOOR_CLEARANCE_M = 5e-4  # a swinging sole's frame stays this far above the floor


class HarnessActuation(crocoddyl.ActuationModelAbstract):
    """Floating-base actuation plus the harness's generalised force (body-weight support).

    tau = [0_6; u] + tau_h(q), tau_h = sum_i J_i(q)^T f_i (:mod:`solver.model.harness`):
    the support is a known external force, and Crocoddyl's contact dynamics take the
    generalised force from the actuation model, so it enters eq. (5) here. tau_h and its
    derivative are Pinocchio's generalised gravity (and its derivatives) of the harness's
    point-mass model on the chain it pulls (``HarnessForce``). Python, called at every knot:
    the constant dtau_du is set once per data, only the chain's block of dtau_dx is written
    (the rest stays zero) and nothing is allocated but Pinocchio's results.
    """

    def __init__(self, state: crocoddyl.StateMultibody, exo: ExoModel, harness: Harness):
        super().__init__(state, state.nv - 6)
        self.force = HarnessForce(exo, harness)
        self.selection = np.vstack([np.zeros((6, self.nu)), np.eye(self.nu)])

    def createData(self) -> crocoddyl.ActuationDataAbstract:
        data = crocoddyl.ActuationDataAbstract(self)
        data.dtau_du[:, :] = self.selection
        return data

    def calc(self, data, x, u=None) -> None:
        tau = data.tau
        tau[:6] = 0.0
        tau[6:] = 0.0 if u is None else u
        tau[self.force.v_index] += self.force.chain_force(x)

    def calcDiff(self, data, x, u=None) -> None:
        data.dtau_dx[self.force.block] = self.force.chain_derivative(x)

    def commands(self, data, x, tau) -> None:
        data.u[:] = tau[6:] - self.force.force(x)[6:]

    def torqueTransform(self, data, x, u) -> None:
        data.Mtau[:, :] = self.selection.T


class _Builder:
    """Turns stages and terms into Crocoddyl models for one problem."""

    def __init__(self, problem: Problem, contact_gains: NDArray = CONTACT_GAINS):
        self.problem = problem
        self.contact_gains = contact_gains
        self.exo = problem.exo
        self.state = crocoddyl.StateMultibody(problem.exo.model)
        support = float(problem.params.body_weight_support)
        self.actuation = (
            HarnessActuation(self.state, problem.exo, Harness.of(problem.exo, support))
            if support > 0.0
            else crocoddyl.ActuationModelFloatingBase(self.state)
        )
        self.nu = self.actuation.nu

    def residual(self, term: Term) -> crocoddyl.ResidualModelAbstract:
        state, nu = self.state, self.nu
        if term.kind == "com":
            return crocoddyl.ResidualModelCoMPosition(state, term.target, nu)
        if term.kind == "torque":
            return crocoddyl.ResidualModelControl(state, nu)
        if term.kind == "state":
            return crocoddyl.ResidualModelState(state, term.target, nu)
        frame_id = self.exo.frame_id(term.frame)
        if term.kind == "foot_translation":
            return crocoddyl.ResidualModelFrameTranslation(state, frame_id, term.target, nu)
        if term.kind == "foot_placement":
            return crocoddyl.ResidualModelFramePlacement(state, frame_id, term.target, nu)
        return crocoddyl.ResidualModelFrameVelocity(
            state, frame_id, pin.Motion(term.target), pin.LOCAL_WORLD_ALIGNED, nu
        )

    def cost(self, term: Term) -> crocoddyl.CostModelResidual:
        if term.scale is not None:
            activation = crocoddyl.ActivationModelWeightedQuad(term.scale)
            return crocoddyl.CostModelResidual(self.state, activation, self.residual(term))
        return crocoddyl.CostModelResidual(self.state, self.residual(term))

    def barrier(
        self, residual: crocoddyl.ResidualModelAbstract, lower: NDArray, upper: NDArray
    ) -> crocoddyl.CostModelResidual:
        bounds = crocoddyl.ActivationBounds(lower, upper)
        activation = crocoddyl.ActivationModelQuadraticBarrier(bounds)
        return crocoddyl.CostModelResidual(self.state, activation, residual)

    def limit_barrier(self) -> crocoddyl.CostModelResidual:
        """Joint ranges (Table II, shrunk) and velocity limits on x (-) neutral."""
        model = self.exo.model
        nv = model.nv
        span = model.upperPositionLimit[7:] - model.lowerPositionLimit[7:]
        lower = np.concatenate(
            [
                np.full(6, -UNBOUNDED),
                model.lowerPositionLimit[7:] + BARRIER_RANGE_MARGIN * span,
                np.full(6, -UNBOUNDED),
                -VELOCITY_SHRINK * model.velocityLimit[6:],
            ]
        )
        upper = np.concatenate(
            [
                np.full(6, UNBOUNDED),
                model.upperPositionLimit[7:] - BARRIER_RANGE_MARGIN * span,
                np.full(6, UNBOUNDED),
                VELOCITY_SHRINK * model.velocityLimit[6:],
            ]
        )
        reference = np.concatenate([pin.neutral(model), np.zeros(nv)])
        return self.barrier(
            crocoddyl.ResidualModelState(self.state, reference, self.nu), lower, upper
        )

    def final_speed_barrier(self) -> crocoddyl.CostModelResidual:
        """Every speed of the last node within FINAL_SPEED_BOUND [m/s, rad/s] (base included,
        as the validation's final-speed check); positions free."""
        nv = self.exo.model.nv
        bound = np.concatenate([np.full(nv, UNBOUNDED), np.full(nv, FINAL_SPEED_BOUND)])
        reference = np.concatenate([pin.neutral(self.exo.model), np.zeros(nv)])
        return self.barrier(
            crocoddyl.ResidualModelState(self.state, reference, self.nu), -bound, bound
        )

    def wrench_cone(self, frame: str, force_n: tuple[float, float]) -> crocoddyl.CostModelResidual:
        """Friction pyramid (friction_share of mu), CoP box (cop_margin_m from every edge)
        and normal-force bounds ``force_n`` [N] of one contact, each with its inset."""
        dims = self.exo.description.dimensions
        params = self.problem.params
        inset = 2.0 * (params.cop_margin_m + COP_INSET_M)
        box = np.array([dims.sole_length_m - inset, dims.sole_width_m - inset])
        mu = FRICTION_INSET * params.friction_share * params.friction_coefficient
        lower, upper = force_n
        upper = max(upper - FORCE_INSET_N, lower + FORCE_INSET_N) if np.isfinite(upper) else upper
        cone = crocoddyl.WrenchCone(
            np.eye(3), mu, box, CONE_FACETS, True, lower + FORCE_INSET_N, min(upper, UNBOUNDED)
        )
        residual = crocoddyl.ResidualModelContactWrenchCone(
            self.state, self.exo.frame_id(frame), cone, self.nu, True
        )
        return self.barrier(residual, cone.lb, cone.ub)

    def wrench_regularisation(self, frame: str, reference: NDArray) -> crocoddyl.CostModelResidual:
        """Load-split cost: the contact wrench (world-aligned at the sole centre, as the
        LOCAL_WORLD_ALIGNED contact expresses it) against its static reference."""
        residual = crocoddyl.ResidualModelContactForce(
            self.state, self.exo.frame_id(frame), pin.Force(reference), 6, self.nu, True
        )
        activation = crocoddyl.ActivationModelWeightedQuad(
            self.problem.weights.contact_wrench_scale()
        )
        return crocoddyl.CostModelResidual(self.state, activation, residual)

    def floor_clearance(self, frame: str) -> crocoddyl.CostModelResidual:
        """A swinging sole's frame above the floor (z >= FLOOR_CLEARANCE_M)."""
        residual = crocoddyl.ResidualModelFrameTranslation(
            self.state, self.exo.frame_id(frame), np.zeros(3), self.nu
        )
        lower = np.array([-UNBOUNDED, -UNBOUNDED, FLOOR_CLEARANCE_M])
        return self.barrier(residual, lower, np.full(3, UNBOUNDED))

    def acceleration_cost(self) -> crocoddyl.CostModelResidual:
        """0.5 |a|^2 on the generalised acceleration (base and joints)."""
        residual = crocoddyl.ResidualModelJointAcceleration(
            self.state, np.zeros(self.state.nv), self.nu
        )
        return crocoddyl.CostModelResidual(self.state, residual)

    def com_box(self, box: tuple[NDArray, NDArray]) -> crocoddyl.CostModelResidual:
        residual = crocoddyl.ResidualModelCoMPosition(self.state, np.zeros(3), self.nu)
        return self.barrier(residual, np.append(box[0], -UNBOUNDED), np.append(box[1], UNBOUNDED))

    def costs(self, terms: tuple[Term, ...], stage: Stage | None) -> crocoddyl.CostModelSum:
        costs = crocoddyl.CostModelSum(self.state, self.nu)
        for term in terms:
            costs.addCost(term.name, self.cost(term), term.weight)
        weights = self.problem.weights
        costs.addCost("limits", self.limit_barrier(), weights.limits)
        if stage is None:  # the terminal node: the motion ends at rest
            costs.addCost("final_speed", self.final_speed_barrier(), weights.limits)
        else:
            for frame in stage.contacts:
                cone = self.wrench_cone(frame, stage.normal_force_n[frame])
                costs.addCost(f"{frame}_wrench_cone", cone, weights.wrench_cone)
                regularisation = self.wrench_regularisation(frame, stage.wrench_reference[frame])
                costs.addCost(f"{frame}_load_split", regularisation, 1.0)
            for frame in BOTH_FEET:
                if frame not in stage.contacts:
                    clearance = self.floor_clearance(frame)
                    costs.addCost(f"{frame}_clearance", clearance, weights.floor_clearance)
            costs.addCost("smoothness", self.acceleration_cost(), stage.acceleration_weight)
            if stage.com_box_m is not None:
                costs.addCost("com_support", self.com_box(stage.com_box_m), weights.com_support)
        return costs

    def contacts(self, stage: Stage) -> crocoddyl.ContactModelMultiple:
        contacts = crocoddyl.ContactModelMultiple(self.state, self.nu)
        for name, placement in sole_placements(stage).items():
            model = crocoddyl.ContactModel6D(
                self.state,
                self.exo.frame_id(name),
                placement,
                pin.LOCAL_WORLD_ALIGNED,
                self.nu,
                self.contact_gains,
            )
            contacts.addContact(name, model)
        return contacts

    def action(
        self,
        stage: Stage,
        terms: tuple[Term, ...],
        dt: float,
    ) -> crocoddyl.IntegratedActionModelEuler:
        # The terminal node (dt = 0) has no control, hence no wrench-cone or CoM barrier.
        costs = self.costs(terms, stage if dt > 0.0 else None)
        dynamics = crocoddyl.DifferentialActionModelContactFwdDynamics(
            self.state, self.actuation, self.contacts(stage), costs, 0.0, True
        )
        effort = self.exo.model.effortLimit[6:]
        dynamics.u_lb, dynamics.u_ub = -effort, effort
        return crocoddyl.IntegratedActionModelEuler(dynamics, dt)

    def shooting_problem(self) -> tuple[crocoddyl.ShootingProblem, tuple[Stage, ...]]:
        problem_stages = stages(self.problem)
        dt = self.problem.time_step_s
        running = [self.action(stage, stage.terms, dt) for stage in problem_stages]
        terminal = self.action(problem_stages[-1], terminal_terms(self.problem), 0.0)
        return crocoddyl.ShootingProblem(self.problem.x0, running, terminal), problem_stages


def build_shooting_problem(
    problem: Problem, contact_gains: NDArray = CONTACT_GAINS
) -> tuple[crocoddyl.ShootingProblem, tuple[Stage, ...]]:
    """Crocoddyl shooting problem of a motion and its stages; ``contact_gains`` the
    Baumgarte gains [1/s^2, 1/s] of its contacts (a coarse level's differ)."""
    return _Builder(problem, contact_gains).shooting_problem()
