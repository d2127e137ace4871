"""A solved walk moved onto a neighbouring walk's soles: the warm start of a new solve.

A solution of the same motion for other parameters (step length, apex) is a poor Box-FDDP
guess as it stands: its stance soles lie where the old problem put them (2 cm away for a
step 0.02 m longer, four steps on), and the Baumgarte contacts turn that into velocity
defects of about 1.1 around the last landing; from it the default walk takes 25-30
iterations (docs/ocp.md, "Warm start from a solved neighbour"). :func:`transfer` moves each
state onto the new problem's contacts, knot by knot:

- q: least-norm Gauss-Newton steps on the stacked task residual r(q): the 6D placement error
  log6(M_c^-1 oMf(q)) of every contact sole of the knot's stage, and the translation error
  of a swinging sole against its old position moved by how far its swing target moved,
  dq = -J^T (J J^T + lambda I)^-1 r: what the tasks do not fix stays as the old solution
  has it;
- v: the old velocity projected onto the contact Jacobian's null space, v - J_c^+ J_c v, so
  the contacts do not move (the velocity half of the Baumgarte error);
- u: the old joint torques, unchanged.

A related solution (another wearer's, ``SolvedMotion.related``) is moved the same way, its
torques scaled by the ratio of the weights the joints carry in the two problems.

The first state is the new problem's start x0; a stored solve that started elsewhere (a
walk from the robot's measured pose, a few mrad off the stored one's standing start) leaves
a gap in the first interval, which Box-FDDP closes. Only a compatible solution (the same
motion, model and schedule, a start within ``START_NEIGHBOURHOOD``:
``SolvedMotion.compatible``) can be moved this way.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import SolverError
from solver.ocp.fddp_library import SolvedMotion, carried_weight_n, swing_targets_of
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import Stage, sole_placements, stages

# Gauss-Newton of one knot: stop below this residual [m, rad] or fail after this many steps.
TRANSFER_TOLERANCE = 1e-10
TRANSFER_MAX_STEPS = 20
TRANSFER_DAMPING = 1e-10  # lambda of the least-norm step [m^2], against a singular J J^T


class TransferFailed(SolverError):
    """A knot's soles could not be placed from the stored state (or it does not fit)."""

    def __init__(self, knot: int, reason: str):
        self.knot = knot
        self.reason = reason
        super().__init__(f"cannot move the stored solution at knot {knot}: {reason}")


def transfer(
    problem: Problem, solved: SolvedMotion
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """The stored solution moved onto ``problem``'s contacts (module docstring): N + 1
    states and N joint torques [N, Nm]; TransferFailed if it is neither compatible nor
    related or a knot's soles cannot be placed."""
    if solved.compatible(problem):
        torque_scale = 1.0
    elif solved.related(problem):
        assert solved.carried_weight_n is not None  # related() checked it
        torque_scale = carried_weight_n(problem) / solved.carried_weight_n
    else:
        raise TransferFailed(0, "not the same motion, model and schedule with a start nearby")
    model = problem.exo.model
    data = model.createData()
    nq, n = model.nq, problem.knots
    problem_stages = stages(problem)
    shift = swing_targets_of(problem) - solved.swing_targets_m  # NaN where a sole is not swung
    moved = [problem.x0.copy()]
    for k in range(1, n + 1):
        # the state x_k starts interval k (the terminal node keeps the last stage's contacts)
        stage = problem_stages[min(k, n - 1)]
        q, v = np.array(solved.xs[k][:nq]), np.array(solved.xs[k][nq:])
        q = _place(problem, data, q, stage, _swing_goals(problem, data, q, stage, shift[k]), k)
        v = _contact_null_velocity(problem, data, q, v, stage)
        moved.append(np.concatenate([q, v]))
    return moved, [torque_scale * np.array(u, dtype=np.float64) for u in solved.us]


def _swing_goals(
    problem: Problem, data: pin.Data, q: NDArray, stage: Stage, shift: NDArray
) -> dict[str, NDArray[np.float64]]:
    """Each swinging sole's goal [m]: where it is at q, moved by ``shift`` (its row of the
    swing-target difference; NaN for a sole without a swing target in either problem)."""
    pin.framesForwardKinematics(problem.exo.model, data, q)
    goals = {}
    for i, frame in enumerate(BOTH_FEET):
        if frame not in stage.contacts and np.all(np.isfinite(shift[i])):
            goals[frame] = data.oMf[problem.exo.frame_id(frame)].translation + shift[i]
    return goals


def _place(
    problem: Problem,
    data: pin.Data,
    q: NDArray,
    stage: Stage,
    swing: dict[str, NDArray[np.float64]],
    knot: int,
) -> NDArray[np.float64]:
    """q moved by least-norm Gauss-Newton steps until the stage's contact soles sit at their
    placements and the swinging soles at ``swing`` [m]."""
    exo, model = problem.exo, problem.exo.model
    placements = sole_placements(stage)
    residual_norm = np.inf
    for _ in range(TRANSFER_MAX_STEPS):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, jacobians = [], []
        for name, placement in placements.items():
            frame = exo.frame_id(name)
            error = placement.actInv(data.oMf[frame])
            rows.append(pin.log6(error).vector)
            jacobians.append(pin.Jlog6(error) @ pin.getFrameJacobian(model, data, frame, pin.LOCAL))
        for name, goal in swing.items():
            frame = exo.frame_id(name)
            rows.append(data.oMf[frame].translation - goal)
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            jacobians.append(jacobian[:3])
        residual, jacobian = np.concatenate(rows), np.vstack(jacobians)
        residual_norm = float(np.max(np.abs(residual)))
        if residual_norm <= TRANSFER_TOLERANCE:
            return q
        gram = jacobian @ jacobian.T + TRANSFER_DAMPING * np.eye(len(residual))
        q = pin.integrate(model, q, -jacobian.T @ np.linalg.solve(gram, residual))
    raise TransferFailed(
        knot, f"sole residual {residual_norm:.3g} after {TRANSFER_MAX_STEPS} steps"
    )


def _contact_null_velocity(
    problem: Problem, data: pin.Data, q: NDArray, v: NDArray, stage: Stage
) -> NDArray[np.float64]:
    """v without the part that moves the stage's contact soles: v - J_c^+ J_c v."""
    exo, model = problem.exo, problem.exo.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jacobian = np.vstack(
        [
            pin.getFrameJacobian(model, data, exo.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
            for name in stage.contacts
        ]
    )
    return v - np.linalg.pinv(jacobian) @ (jacobian @ v)
