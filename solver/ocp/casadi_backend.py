"""CasADi backend: direct multiple shooting with hard constraints, solved by IPOPT.

Transcription (docs/ocp.md): nodes k = 0..N carry q_k = q_ws,k (+) dq_k and v_k; intervals
carry tau_k and the sole wrenches lambda_k (LOCAL). The dynamics are the Crocoddyl scheme
(semi-implicit Euler: a_k = (v_{k+1} - v_k) / dt, q_{k+1} = q_k (+) v_{k+1} dt) with the
contact dynamics of eq. (2) in residual form from ``solver.symbolic``, and the contacts held
at position level (sole placement fixed at every node it touches the floor). Hard
constraints the paper's DDP cannot carry: joint ranges (Table II), joint speeds, torque
limits, unilateral normal force, friction pyramid, CoP inside each sole and, for the static
walk, the CoM ground projection inside the support polygon at every node. The cost is the
same stage terms as the ``fddp`` backend without its barriers. Warm-started from ``fddp``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import Infeasible, JobCancelled
from solver.model.support import convex_hull
from solver.ocp.assemble import assemble_trajectory
from solver.ocp.casadi_terms import SymbolicModel
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import Stage, stages, terminal_terms
from solver.symbolic import FrameContact, contact_residuals_function
from solver.trajectory import Trajectory

MIN_NORMAL_FORCE_N = 1.0
CONE_SHRINK = 0.95  # fraction of the sole half-size the CoP may use
STATIC_MARGIN_M = 0.005  # CoM margin inside the double-support polygon
MAX_ITERATIONS = 300
IPOPT_OPTIONS = {"tol": 1e-6, "acceptable_tol": 1e-4, "mu_init": 1e-4, "max_iter": MAX_ITERATIONS,
                 "print_level": 0, "bound_push": 1e-8, "bound_frac": 1e-8,
                 "mu_strategy": "adaptive", "linear_solver": "mumps"}


@dataclass
class _Blocks:
    """Decision variables or constraints with bounds, start values and group names."""

    symbols: list[ca.MX] = field(default_factory=list)
    lower: list[NDArray] = field(default_factory=list)
    upper: list[NDArray] = field(default_factory=list)
    start: list[NDArray] = field(default_factory=list)
    groups: list[str] = field(default_factory=list)

    def add(self, expression: ca.MX, lower: NDArray | float, upper: NDArray | float,
            group: str, start: NDArray | None = None) -> ca.MX:
        size = expression.numel()
        self.symbols.append(expression)
        self.lower.append(np.broadcast_to(np.asarray(lower, dtype=float), (size,)).copy())
        self.upper.append(np.broadcast_to(np.asarray(upper, dtype=float), (size,)).copy())
        self.start.append(np.zeros(size) if start is None else np.asarray(start, float))
        self.groups += [group] * size
        return expression

    def stacked(self) -> tuple[ca.MX, NDArray, NDArray, NDArray]:
        return (ca.vertcat(*self.symbols), np.concatenate(self.lower),
                np.concatenate(self.upper), np.concatenate(self.start))


def _sole_polygon(problem: Problem, stage: Stage, margin_m: float) -> NDArray:
    """Half-planes (k x 3: a_x, a_y, b) of the support polygon shrunk by ``margin_m``."""
    if stage.com_box_m is not None:
        lower, upper = stage.com_box_m
        return np.array([[1, 0, upper[0]], [-1, 0, -lower[0]], [0, 1, upper[1]],
                         [0, -1, -lower[1]]], dtype=float)
    dims = problem.exo.description.dimensions
    hx, hy = dims.sole_length_m / 2, dims.sole_width_m / 2
    local = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    corners = np.vstack([(local @ stage.phase.soles[name].rotation.T
                          + stage.phase.soles[name].translation)[:, :2]
                         for name in stage.contacts])
    hull = convex_hull(corners)
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, hull) - margin_m
    return np.column_stack([normals, offsets])


class _Transcription:
    """The NLP of one problem, warm-started from a trajectory of the same problem."""

    def __init__(self, problem: Problem, warm: Trajectory):
        self.problem, self.warm = problem, warm
        self.exo = problem.exo
        self.model = problem.exo.model
        self.sym = SymbolicModel(problem.exo, BOTH_FEET)
        self.stages = stages(problem)
        self.x, self.g = _Blocks(), _Blocks()
        self.residuals: dict[tuple[str, ...], ca.Function] = {}
        self.q: list[ca.MX] = []
        self.v: list[ca.MX] = []
        self.tau: list[ca.MX] = []
        self.lam: list[ca.MX] = []
        self.objective = ca.MX(0.0)
        self._nodes()
        self._intervals()

    def residual_function(self, contacts: tuple[str, ...]) -> ca.Function:
        if contacts not in self.residuals:
            self.residuals[contacts] = contact_residuals_function(
                self.model, [FrameContact(name) for name in contacts], "floating_base")
        return self.residuals[contacts]

    def _nodes(self) -> None:
        model, nv = self.model, self.model.nv
        lower_q = model.lowerPositionLimit[7:]
        upper_q = model.upperPositionLimit[7:]
        speed = model.velocityLimit[6:]
        for k in range(self.problem.knots + 1):
            q_ws, v_ws = self.warm.q[k], self.warm.v[k]
            fixed = k == 0
            dq_lower = np.concatenate([np.full(6, -np.inf), lower_q - q_ws[7:]])
            dq_upper = np.concatenate([np.full(6, np.inf), upper_q - q_ws[7:]])
            if fixed:
                dq_lower = dq_upper = np.zeros(nv)
            dq = self.x.add(ca.MX.sym(f"dq_{k}", nv), dq_lower, dq_upper, "joint ranges")
            v_lower = np.concatenate([np.full(6, -np.inf), -speed])
            v_upper = -v_lower
            if fixed:
                v_lower = v_upper = self.problem.x0[model.nq:]
            v = self.x.add(ca.MX.sym(f"v_{k}", nv), v_lower, v_upper, "joint speeds",
                           v_ws if not fixed else v_lower)
            self.q.append(self.sym.integrate(ca.DM(q_ws), dq))
            self.v.append(v)

    def _wrench_start(self, k: int, contacts: tuple[str, ...]) -> NDArray:
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.warm.q[k])
        parts = []
        for name in contacts:
            rotation = data.oMf[self.exo.frame_id(name)].rotation
            wrench = self.warm.contact_wrench[k, BOTH_FEET.index(name)]
            parts += [rotation.T @ wrench[:3], rotation.T @ wrench[3:]]
        return np.concatenate(parts)

    def _contact_limits(self, lam: ca.MX, contacts: tuple[str, ...]) -> None:
        dims = self.exo.description.dimensions
        mu = float(self.problem.params.friction_coefficient) / np.sqrt(2.0)  # inner pyramid
        hx, hy = CONE_SHRINK * dims.sole_length_m / 2, CONE_SHRINK * dims.sole_width_m / 2
        for i, _ in enumerate(contacts):
            fx, fy, fz, mx, my = (lam[6 * i + j] for j in range(5))
            friction = ca.vertcat(fx - mu * fz, -fx - mu * fz, fy - mu * fz, -fy - mu * fz)
            self.g.add(friction, -np.inf, 0.0, "friction cone")
            cop = ca.vertcat(mx - hy * fz, -mx - hy * fz, my - hx * fz, -my - hx * fz)
            self.g.add(cop, -np.inf, 0.0, "centre of pressure in sole")

    def _intervals(self) -> None:
        dt = self.problem.time_step_s
        effort = self.model.effortLimit[6:]
        previous: tuple[str, ...] = BOTH_FEET
        for k, stage in enumerate(self.stages):
            tau = self.x.add(ca.MX.sym(f"tau_{k}", 20), -effort, effort, "torque limits",
                             self.warm.tau[k])
            lam_lower = np.tile([-np.inf, -np.inf, MIN_NORMAL_FORCE_N, -np.inf, -np.inf,
                                 -np.inf], len(stage.contacts))
            lam = self.x.add(ca.MX.sym(f"lambda_{k}", 6 * len(stage.contacts)), lam_lower,
                             np.inf, "unilateral normal force",
                             self._wrench_start(k, stage.contacts))
            self.tau.append(tau)
            self.lam.append(lam)
            q0, q1, v0, v1 = self.q[k], self.q[k + 1], self.v[k], self.v[k + 1]
            self.g.add(self.sym.difference(self.sym.integrate(q0, v1 * dt), q1), 0.0, 0.0,
                       "integration")
            dynamics = self.residual_function(stage.contacts)(q0, v0, (v1 - v0) / dt, tau,
                                                              lam)[0]
            self.g.add(dynamics, 0.0, 0.0, "dynamics eq. (2)")
            for name in stage.contacts:
                target = stage.phase.soles[name]
                self.g.add(self.sym.placement_error(q1, name, target), 0.0, 0.0, "contact")
                if name not in previous:
                    self.g.add(self.sym.placement_error(q0, name, target), 0.0, 0.0,
                               "contact")
            self._contact_limits(lam, stage.contacts)
            if self.problem.kind == "walk":
                planes = _sole_polygon(self.problem, stage, STATIC_MARGIN_M)
                com = self.sym.com_position(q1)[:2]
                self.g.add(ca.DM(planes[:, :2]) @ com - ca.DM(planes[:, 2]), -np.inf, 0.0,
                           "CoM in support polygon")
            self.objective += dt * self.sym.cost(stage.terms, q0, v0, tau)
            previous = stage.contacts
        self.objective += self.sym.cost(terminal_terms(self.problem), self.q[-1], self.v[-1],
                                        None)


class _IterationCallback(ca.Callback):
    """IPOPT iteration callback: progress report and cancellation (returns 1 to stop)."""

    def __init__(self, nx: int, ng: int, lbg: NDArray, ubg: NDArray,
                 on_iteration: Callable[[Progress], None] | None,
                 should_cancel: Callable[[], bool] | None):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.lbg, self.ubg = nx, ng, lbg, ubg
        self.on_iteration, self.should_cancel = on_iteration, should_cancel
        self.iteration = 0
        self.cancelled = False
        self.construct("iteration_callback", {"enable_fd": False})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        return ca.Sparsity.dense(sizes.get(name, 0), 1)

    def eval(self, arg: list) -> list:
        self.iteration += 1
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        violation = float(np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0).max())
        if self.on_iteration is not None:
            cost = float(arg[ca.nlpsol_out().index("f")])
            self.on_iteration(Progress(self.iteration, cost, violation,
                                       self.iteration / MAX_ITERATIONS))
        if self.should_cancel is not None and self.should_cancel():
            self.cancelled = True
            return [1]
        return [0]


def worst_violations(groups: list[str], values: NDArray, lower: NDArray, upper: NDArray
                     ) -> dict[str, float]:
    """Largest bound or constraint violation per named group."""
    excess = np.maximum(np.maximum(lower - values, values - upper), 0.0)
    worst: dict[str, float] = {}
    for group, value in zip(groups, excess, strict=True):
        worst[group] = max(worst.get(group, 0.0), float(value))
    return worst


def solve_casadi(problem: Problem, on_iteration: Callable[[Progress], None] | None = None,
                 should_cancel: Callable[[], bool] | None = None,
                 warm: Trajectory | None = None) -> Trajectory:
    """Solve with IPOPT from a warm start (the ``fddp`` solution unless given).

    Raises Infeasible naming the most violated constraint group if IPOPT proves the
    constrained problem locally infeasible; JobCancelled if asked to stop.
    """
    if warm is None:
        from solver.ocp.solve import solve as solve_backend

        warm = solve_backend(problem, "fddp", should_cancel=should_cancel)
    build_start = time.perf_counter()
    nlp = _Transcription(problem, warm)
    x, lbx, ubx, x0 = nlp.x.stacked()
    g, lbg, ubg, _ = nlp.g.stacked()
    callback = _IterationCallback(x.numel(), g.numel(), lbg, ubg, on_iteration, should_cancel)
    solver = ca.nlpsol("ocp", "ipopt", {"x": x, "f": nlp.objective, "g": g},
                       {"ipopt": IPOPT_OPTIONS, "print_time": False,
                        "iteration_callback": callback})
    start = time.perf_counter()
    result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    elapsed = time.perf_counter() - start
    stats = solver.stats()
    if callback.cancelled:
        raise JobCancelled(callback.iteration)
    x_opt = np.asarray(result["x"]).ravel()
    worst = {**worst_violations(nlp.x.groups, x_opt, lbx, ubx),
             **worst_violations(nlp.g.groups, np.asarray(result["g"]).ravel(), lbg, ubg)}
    if stats["return_status"] in ("Infeasible_Problem_Detected",
                                  "Restoration_Failed") and max(worst.values()) > 1e-4:
        group = max(worst, key=worst.get)
        raise Infeasible(group, f"IPOPT: {stats['return_status']}; worst violation "
                         f"{worst[group]:.3g} in {group!r}")
    values = ca.Function("values", [x], [ca.horzcat(*nlp.q), ca.horzcat(*nlp.v),
                                         ca.horzcat(*nlp.tau)])(x_opt)
    q, v, tau = (np.asarray(item).T for item in values)
    lam = [np.asarray(ca.Function("lam", [x], [item])(x_opt)).ravel() for item in nlp.lam]
    return assemble_trajectory(
        problem, np.hstack([q, v]), tau, _world_wrenches(problem, q, nlp.stages, lam),
        backend="casadi", converged=bool(stats["success"]),
        iterations=int(stats["iter_count"]), solve_time_s=elapsed,
        cost=float(result["f"]),
        extra={"status": stats["return_status"], "build_time_s": start - build_start,
               "warm_start_solve_time_s": warm.stats.solve_time_s,
               "variables": int(x.numel()), "constraints": int(g.numel()),
               "worst_violation": worst, "knots": problem.knots})


def _world_wrenches(problem: Problem, q: NDArray, problem_stages: tuple[Stage, ...],
                    lam: list[NDArray]) -> list[dict[str, NDArray]]:
    """LOCAL sole wrenches -> world-aligned at the sole centre (the Trajectory convention)."""
    model, data = problem.exo.model, problem.exo.model.createData()
    result = []
    for k, stage in enumerate(problem_stages):
        pin.framesForwardKinematics(model, data, q[k])
        wrenches = {}
        for i, name in enumerate(stage.contacts):
            rotation = data.oMf[problem.exo.frame_id(name)].rotation
            local = lam[k][6 * i: 6 * i + 6]
            wrenches[name] = np.concatenate([rotation @ local[:3], rotation @ local[3:]])
        result.append(wrenches)
    return result
