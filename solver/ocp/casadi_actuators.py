"""Table I actuator limits inside the casadi OCP, through the explicit loop closures.

Formulation: the compiled resolution with its derivatives (``solver.hybrid``), linearised
about the transcription's own warm start and re-linearised until the exact map agrees.
Each node's joints are y = y_ws + dy (the transcription's variables are the deviation from
the warm start), so with a = act(y_ws) and G_a = d act / dy at y_ws, the rows

    lower <= a + G_a dy <= upper          (positions, Table I range, node k+1)
    |G_a yd| <= v_max                     (speeds, node k+1)
    |G_a(y_k)^-T tau_k + D_k dy_k| <= F_max   (forces by virtual power, interval k)

with D_k = d(G_a^-T tau_ws) / dy at the warm start (tau_ws its torques; central
differences of the compiled map, FORCE_STEP): the force rows' first-order term in the
joints, without which a round's solution that moves the joints sees the force map of the
joints it left, and the rounds did not settle where a limit binds while the posture
changes fast (the 1.95 m / 110 kg stand: 23.8 of excess after 3 rounds; docs/wearer.md).
All rows are linear in the variables, so they add nothing to the Lagrangian Hessian and their
Jacobian is exact; ``tau_k`` are the tree abstraction's joint torques, which carry the
contact wrenches and the harness already, so u = G_a^-T tau is actuation-space inverse
dynamics with the trajectory's own forces. After a solve, the exact map
(:func:`exact_excess`) is evaluated at the solution; if it exceeds a limit the problem is
transcribed again around that solution (at most MAX_ROUNDS times). Forces are bounded at
FORCE_SHARE of Table I, so that the full hybrid model's inverse dynamics, which the
validation uses (its rods' and links' own inertia differ slightly from the tree
abstraction's), stay within Table I.

Why not the other formulation (the dependent joints as variables with the implicit loop
equations phi(q) = 0 as constraints): the hips and ankles alone add 4 x 18 = 72 dependent
coordinates and 72 equality rows per node, the knees 12, the spine 18: about 100 extra
variables and rows per node (the walk's 184 nodes: 18,000 more), each with the second
derivatives of the loop kinematics in the Hessian; and the hybrid model's loops live in
its own spanning tree (122 joints), not in the 20-joint tree the OCP's symbolic dynamics
are built from. The linearised compiled resolution reuses the hybrid model as the
validation does, adds 60 linear rows per interval, and converges in one or two rounds
because the warm start (the fddp solution) is already close.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from solver.errors import SolverFailed
from solver.hybrid import HybridModelError, shared_kinematic_model
from solver.model import ExoModel, actuators, independent_joint_names, joint_range

MAX_ROUNDS = 3
FORCE_SHARE = 0.98
EXACT_TOLERANCE = 1e-4  # [m, rad, m/s, rad/s, N, Nm]: what the exact check lets through
# [m, rad]: how far past a Table II bound a previous round's solution may lie and still be
# linearised at the bound (IPOPT relaxes its bounds by 1e-8 relative, and stops within its
# constraint tolerance); beyond it the hybrid model's refusal stands
RANGE_SLACK = 1e-6
FORCE_STEP = 1e-6  # [m, rad]: central-difference step of D_k
PARAMETERS = 20 + 400 + 400 + 400  # a, G_a (node k+1), G_a^-T and D (node k), column-major


def limits() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """(lower, upper, speed, force) of the 20 actuators (Table I order)."""
    specs = actuators()
    return (
        np.array([s.lower for s in specs]),
        np.array([s.upper for s in specs]),
        np.array([s.max_velocity for s in specs]),
        FORCE_SHARE * np.array([s.limit for s in specs]),
    )


def linearisation(exo: ExoModel, q0: NDArray, q1: NDArray, tau0: NDArray) -> NDArray[np.float64]:
    """Parameters of one interval: act(y_1), G_a(y_1), G_a(y_0)^-T and D(y_0, tau0),
    flattened column-major (tau0: the warm start's 20 joint torques over the interval).

    A warm start slightly past a stroke is linearised there (the rows pull it back); one the
    full hybrid model refuses (a joint outside its Table II range, loops that cannot close)
    raises SolverFailed naming it: there is nothing to linearise about.
    """
    hybrid = shared_kinematic_model(exo)  # memoised per model identity
    y0, y1 = _within_ranges(q0[7:]), _within_ranges(q1[7:])
    try:
        position, jacobian1 = hybrid.actuator_map(y1)
        force_map = np.linalg.inv(hybrid.actuator_map(y0)[1]).T
        derivative = _force_derivative(hybrid, y0, np.asarray(tau0, dtype=float))
    except HybridModelError as error:
        raise SolverFailed(
            "casadi", f"its warm start leaves the full hybrid model's reach: {error}"
        ) from error
    return np.concatenate(
        [
            position,
            jacobian1.ravel(order="F"),
            force_map.ravel(order="F"),
            derivative.ravel(order="F"),
        ]
    )


def _force_derivative(hybrid, y: NDArray, tau: NDArray) -> NDArray[np.float64]:
    """d(G_a(y)^-T tau) / dy (20 x 20) by central differences, each joint stepped by
    FORCE_STEP inward of a Table II bound it sits on (a one-sided difference there)."""
    lower, upper = _table_ii()
    ahead = np.tile(y, (y.size, 1))
    behind = ahead.copy()
    steps = np.arange(y.size)
    ahead[steps, steps] = np.minimum(y + FORCE_STEP, upper)
    behind[steps, steps] = np.maximum(y - FORCE_STEP, lower)
    # G_a^T of every stepped posture, solved for tau in one batched call
    transposed = np.array([hybrid.actuator_map(p)[1].T for p in (*ahead, *behind)])
    solved = np.linalg.solve(transposed, np.broadcast_to(tau, (2 * y.size, tau.size))[..., None])
    forward, backward = solved[: y.size, :, 0], solved[y.size :, :, 0]
    return ((forward - backward) / (ahead[steps, steps] - behind[steps, steps])[:, None]).T


def _table_ii() -> tuple[NDArray, NDArray]:
    ranges = [joint_range(name) for name in independent_joint_names()]
    return np.array([r.lower for r in ranges]), np.array([r.upper for r in ranges])


def _within_ranges(y: NDArray) -> NDArray[np.float64]:
    """Joints ``y`` [m, rad] moved onto their Table II bounds where they lie past them by at
    most RANGE_SLACK (a solution with a joint on its bound, as IPOPT returns it); the rest
    as it is, for the hybrid model to accept or refuse."""
    y = np.array(y, dtype=float)
    lower, upper = _table_ii()
    near = (y >= lower - RANGE_SLACK) & (y <= upper + RANGE_SLACK)
    y[near] = np.clip(y[near], lower[near], upper[near])
    return y


def exact_excess(exo: ExoModel, q: NDArray, v: NDArray, tau: NDArray) -> float:
    """Largest excess over the rows' limits of the exact map at a solution: positions and
    speeds at nodes 1..N, forces over the intervals; inf where the hybrid model refuses."""
    hybrid = shared_kinematic_model(exo)  # memoised per model identity
    lower, upper, speed, force = limits()
    worst = 0.0
    for k in range(1, q.shape[0]):
        y = _within_ranges(q[k, 7:])
        try:
            position, jacobian = hybrid.actuator_map(y)
            force_map = np.linalg.inv(hybrid.actuator_map(_within_ranges(q[k - 1, 7:]))[1]).T
        except HybridModelError:
            return float("inf")
        excess = (
            np.maximum(position - upper, lower - position).max(),
            (np.abs(jacobian @ v[k, 6:]) - speed).max(),
            (np.abs(force_map @ tau[k - 1]) - force).max(),
        )
        worst = max(worst, *excess)
    return float(worst)
