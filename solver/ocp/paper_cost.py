"""The paper's cost (eq. (6)) of any trajectory, evaluated with Pinocchio.

The same :mod:`solver.ocp.stages` terms the backends optimise, without the barrier and
constraint terms, so the two backends' solutions are compared on one objective.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.ocp.costs import Term
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import stages, terminal_terms


def _state_difference(exo: ExoModel, target: NDArray, q: NDArray, v: NDArray) -> NDArray:
    nq = exo.model.nq
    return np.concatenate([pin.difference(exo.model, target[:nq], q), v - target[nq:]])


def term_value(
    exo: ExoModel, data: pin.Data, term: Term, q: NDArray, v: NDArray, tau: NDArray | None
) -> float:
    """0.5 * weight * |r|^2_W of one term; ``data`` must hold kinematics of (q, v)."""
    if term.kind == "com":
        residual = data.com[0] - term.target
    elif term.kind == "torque":
        residual = tau
    elif term.kind == "state":
        residual = np.sqrt(term.scale) * _state_difference(exo, term.target, q, v)
    elif term.kind == "foot_translation":
        residual = data.oMf[exo.frame_id(term.frame)].translation - term.target
    elif term.kind == "foot_placement":
        residual = pin.log6(term.target.actInv(data.oMf[exo.frame_id(term.frame)])).vector
    else:
        residual = (
            pin.getFrameVelocity(
                exo.model, data, exo.frame_id(term.frame), pin.LOCAL_WORLD_ALIGNED
            ).vector
            - term.target
        )
    return 0.5 * term.weight * float(residual @ residual)


def _node_cost(
    exo: ExoModel,
    data: pin.Data,
    terms: tuple[Term, ...],
    q: NDArray,
    v: NDArray,
    tau: NDArray | None,
) -> float:
    pin.forwardKinematics(exo.model, data, q, v)
    pin.updateFramePlacements(exo.model, data)
    pin.centerOfMass(exo.model, data, q, False)
    return sum(term_value(exo, data, term, q, v, tau) for term in terms)


def paper_cost(problem: Problem, q: NDArray, v: NDArray, tau: NDArray) -> float:
    """sum_k dt * l(x_k, u_k) + l_N(x_N) over a trajectory (q (N+1, nq), v, tau (N, 20))."""
    exo, data = problem.exo, problem.exo.model.createData()
    dt = problem.time_step_s
    running = sum(
        dt * _node_cost(exo, data, stage.terms, q[k], v[k], tau[k])
        for k, stage in enumerate(stages(problem))
    )
    return running + _node_cost(exo, data, terminal_terms(problem), q[-1], v[-1], None)


def regularisation_cost(
    problem: Problem, q: NDArray, a: NDArray, contact_wrench: NDArray, in_contact: NDArray
) -> float:
    """The two terms both backends add to eq. (6), summed like it (times dt per interval).

    Load split: 0.5 sum_i |W (lambda_i - lambda_ref,i)|^2 with lambda_i the LOCAL wrench of
    contact sole i (``contact_wrench`` is world-aligned, rotated here by the sole's placement
    at q_k) and lambda_ref its static reference (:mod:`solver.ocp.force_distribution`), W
    ``CostWeights.contact_wrench_scale``; smoothness: 0.5 w_k |a_k|^2, w_k the stage's
    ``acceleration_weight`` (:mod:`solver.ocp.smoothness`).
    """
    exo, data = problem.exo, problem.exo.model.createData()
    weights, dt = problem.weights, problem.time_step_s
    scale = weights.contact_wrench_scale()
    total = 0.0
    for k, stage in enumerate(stages(problem)):
        pin.framesForwardKinematics(exo.model, data, q[k])
        for i, name in enumerate(BOTH_FEET):
            if not in_contact[k, i]:
                continue
            rotation = data.oMf[exo.frame_id(name)].rotation
            world = contact_wrench[k, i] - stage.wrench_reference[name]
            local = np.concatenate([rotation.T @ world[:3], rotation.T @ world[3:]])
            total += dt * 0.5 * float(scale @ local**2)
        total += dt * 0.5 * stage.acceleration_weight * float(a[k] @ a[k])
    return total
