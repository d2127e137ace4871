"""CasADi backend: direct multiple shooting with hard constraints, solved by IPOPT.

Transcription (docs/ocp.md): node k carries z_k = (dq_k, v_k) with q_k = q_ws,k (+) dq_k
around the warm start; interval k carries u_k = (tau_k, lambda_k), lambda the LOCAL sole
wrenches. Dynamics: Crocoddyl's semi-implicit Euler (a_k = (v_{k+1} - v_k) / dt,
q_{k+1} = q_k (+) v_{k+1} dt) with eq. (2) in residual form from ``solver.symbolic``; contacts
held at position level at every node a sole touches the floor. Hard constraints the paper's
DDP cannot carry: joint ranges (Table II), joint speeds, torque limits (less a reserve for
the joint controllers' feedback, TRACKING_TORQUE_RESERVE), unilateral normal
force, friction pyramid, CoP inside each sole, joint accelerations and jerks within their
comfort bounds (the jerk rows, coupling three nodes, are linear: :mod:`casadi_jerk`) and,
for the static walk, the CoM ground projection inside the support polygon at every node.
The cost is the ``fddp`` backend's stage terms without its barriers. One SX function per
contact configuration is mapped over its intervals, so the NLP graph (and its derivatives)
stays small.
"""

from __future__ import annotations

import ctypes
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import Infeasible, JobCancelled, SolverFailed
from solver.native.heap import heap_kept
from solver.ocp.assemble import assemble_trajectory
from solver.ocp.casadi_actuators import EXACT_TOLERANCE, MAX_ROUNDS, exact_excess
from solver.ocp.casadi_cache import FunctionCache, write_pending
from solver.ocp.casadi_jerk import JerkRows
from solver.ocp.casadi_stage import StageFunction, node_support_planes
from solver.ocp.casadi_terms import SymbolicModel, slot_cost, slot_values, slots
from solver.ocp.casadi_violations import HARD_TOLERANCE, check_hard_constraints, worst_violations
from solver.ocp.casadi_warm_start import WARM_START_SHARE, check_cancel, fddp_warm_start
from solver.ocp.costs import FINAL_SPEED_BOUND
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import stages, terminal_terms
from solver.trajectory import Trajectory

MAX_ITERATIONS = 300
# Share of every joint's torque limit (the tree abstraction's ``effortLimit``, the drives of
# the forward simulation) the plan leaves to the joint controllers' feedback: |tau| <= 0.9
# of the limit. A drive planned at 100 % has nothing left to correct a tracking error with;
# where gravity pulls a joint away from its reference (the spine pitch carrying the upper
# body) the error then grows unopposed. The 1.95 m / 110 kg sit parked spine_pitch at 57.0 of
# 57 Nm, in a final posture that needs 56.98 Nm to hold, and the upper body fell 0.48 rad
# forward in the replay's final hold (docs/wearer.md). 10 % of the limit is the PD drive's
# effort at a tenth of its full-effort error (2 mrad, solver.replay.gains).
TRACKING_TORQUE_RESERVE = 0.1
IPOPT_OPTIONS = {
    "tol": 1e-6,
    "acceptable_tol": 1e-4,
    "mu_init": 1e-4,
    "max_iter": MAX_ITERATIONS,
    "constr_viol_tol": HARD_TOLERANCE,
    "acceptable_constr_viol_tol": HARD_TOLERANCE,
    "print_level": 0,
    "bound_push": 1e-8,
    "bound_frac": 1e-8,
    # IPOPT's warm-start initialisation: the primal point as given (pushed 1e-8 inside its
    # bounds, as above), the bound multipliers from lam_x0 (zero) pushed to 1e-8 instead of
    # bound_mult_init_val 1, and no least-squares estimate of the constraint multipliers.
    # From the fddp solution the default sit and stand take 2 iterations instead of 6, the
    # walk 13 instead of 11 for 27 % less CPU (fewer linear solves in the search direction),
    # each at the same optimum (cost to 7e-10 relative; docs/ocp.md, "Warm-start
    # initialisation").
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-8,
    "warm_start_bound_frac": 1e-8,
    "warm_start_slack_bound_push": 1e-8,
    "warm_start_slack_bound_frac": 1e-8,
    "warm_start_mult_bound_push": 1e-8,
    "mu_strategy": "adaptive",
    "linear_solver": "mumps",
    # MUMPS's pivot order AMD instead of the AMF its automatic choice takes here: the sit's
    # analysis 21 % fewer instructions for 8 % more per factorisation, 6.3 % fewer in all
    # (callgrind); the walk's IPOPT CPU less in 5 of 6 interleaved rounds; the same iterates
    # to 1e-10 (docs/ocp.md, "Where a two-iteration sit spends its time")
    "mumps_pivot_order": 0,
    "sb": "yes",
}  # sb: no banner on stdout (it would break `exo solve --json`)


# The OpenBLAS CasADi ships for MUMPS, by the name libcoinmumps links it with (the wheel
# holds three copies of it under different names: loading another one by path would start a
# second, unused OpenBLAS)
CASADI_OPENBLAS = "libcasadi-tp-openblas.so.0"
# The mapped stage derivatives (Jacobian, cost gradient, Hessian) are evaluated by CasADi's
# "serial" map. Its "thread" map (two threads) was tried and removed: it gained the walk
# nothing measurable on the shared host, and its values, equal to the serial map's in every
# run here, differed from them in one CI run (1,551 of 9,980 nonzeros, 3.4e-6 relative;
# docs/ocp.md, "Threaded stage derivatives"), which a plan must not depend on.
MAP = "serial"


@contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Holds MUMPS's OpenBLAS (CASADI_OPENBLAS, which threadpoolctl does not recognise) to
    one thread for the solve, and restores its count; nothing if it is not loaded.

    MUMPS's dense frontal updates are small; on our shared 2-core hosts the second BLAS
    thread mostly spins waiting for a core (docs/ocp.md, "Compiled stage functions")."""
    try:  # RTLD_NOLOAD: the copy the process already has, or OSError
        blas = ctypes.CDLL(CASADI_OPENBLAS, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        before = int(blas.openblas_get_num_threads())
    except (OSError, AttributeError):
        yield
        return
    blas.openblas_set_num_threads(1)
    try:
        yield
    finally:
        blas.openblas_set_num_threads(before)


class _IterationCallback(ca.Callback):
    """IPOPT iteration callback: progress report and cancellation (returns 1 to stop)."""

    def __init__(
        self,
        nx: int,
        ng: int,
        lbg: NDArray,
        ubg: NDArray,
        on_iteration: Callable[[Progress], None] | None,
        should_cancel: Callable[[], bool] | None,
        fraction_start: float = 0.0,
    ):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.lbg, self.ubg = nx, ng, lbg, ubg
        self.fraction_start = fraction_start  # share of the job done before IPOPT starts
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
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        return ca.Sparsity.dense(sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg: list) -> list:
        self.iteration += 1
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        violation = float(np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0).max())
        if self.on_iteration is not None:
            cost = float(arg[ca.nlpsol_out().index("f")])
            share = self.iteration / MAX_ITERATIONS
            self.on_iteration(
                Progress(
                    self.iteration,
                    cost,
                    violation,
                    self.fraction_start + (1.0 - self.fraction_start) * share,
                )
            )
        if self.should_cancel is not None and self.should_cancel():
            self.cancelled = True
            return [1]
        return [0]


def _world_to_local(
    problem: Problem, q: NDArray, wrenches: NDArray, contacts: tuple[str, ...]
) -> NDArray:
    """World-aligned sole wrenches of one interval -> LOCAL, stacked in ``contacts`` order."""
    model, data = problem.exo.model, problem.exo.model.createData()
    pin.framesForwardKinematics(model, data, q)
    parts = []
    for name in contacts:
        rotation = data.oMf[problem.exo.frame_id(name)].rotation
        wrench = wrenches[BOTH_FEET.index(name)]
        parts += [rotation.T @ wrench[:3], rotation.T @ wrench[3:]]
    return np.concatenate(parts)


class _Transcription:
    """The NLP of one problem around a warm start of the same problem."""

    def __init__(self, problem: Problem, warm: Trajectory, cache: FunctionCache, jerk: JerkRows):
        self.problem, self.warm, self.jerk = problem, warm, jerk
        model = problem.exo.model
        nv, n = model.nv, problem.knots
        self.stages = stages(problem)
        sym = SymbolicModel(problem.exo)
        keys = sorted({stage.contacts for stage in self.stages})
        self.functions = {key: StageFunction(problem, sym, key, cache) for key in keys}
        requests = [r for key in keys for r in self.functions[key].requests()]
        loaded = iter(cache.many(requests))
        # per contact set: (Jacobian, cost gradient, Hessian), compiled when the cache is; the
        # NLP's f and g stay CasADi functions (nlpsol differentiates them once for its
        # multipliers, a compiled function has no derivatives)
        self.evaluators = {key: tuple(next(loaded) for _ in range(3)) for key in keys}
        self.indices = {
            key: [k for k, s in enumerate(self.stages) if s.contacts == key] for key in keys
        }
        self.z = ca.MX.sym("z", 2 * nv, n + 1)
        self.u = {
            key: ca.MX.sym(f"u_{len(key)}_{key[0]}", self.functions[key].nu, len(self.indices[key]))
            for key in keys
        }
        neutral_x = np.concatenate([pin.neutral(model), np.zeros(nv)])
        constraints, costs, self.rows = [], [], []
        self.params: dict[tuple[str, ...], NDArray] = {}
        self.sym = sym
        for key in keys:
            idx = self.indices[key]
            function = self.functions[key]
            params = np.column_stack(
                [
                    function.parameters(
                        self.stages[k],
                        warm.q[k],
                        warm.q[k + 1],
                        warm.tau[k],
                        neutral_x,
                        node_support_planes(problem, self.stages, k),
                    )
                    for k in idx
                ]
            )
            g, cost = function.function.map(len(idx))(
                self.z[:, idx], self.z[:, [k + 1 for k in idx]], self.u[key], ca.DM(params)
            )
            constraints.append(ca.vec(g))
            costs.append(ca.sum2(cost))
            self.params[key] = params
            for k in idx:
                previous = self.stages[k - 1].contacts if k > 0 else BOTH_FEET
                landing = tuple(name not in previous for name in key)
                self.rows.append(
                    function.rows(
                        landing,
                        problem.kind == "walk",
                        node_support_planes(problem, self.stages, k),
                    )
                )
        self.g = ca.vertcat(*constraints, ca.mtimes(jerk.matrix, ca.vec(self.z)))
        self.objective = problem.time_step_s * sum(costs) + self.terminal(self.z[:, -1])
        self.x = ca.vertcat(ca.vec(self.z), *(ca.vec(self.u[key]) for key in keys))
        self.keys = keys

    def hessian_function(self) -> ca.Function:
        """hess_lag(x, p, lam_f, lam_g) -> triu Hessian of lam_f f + lam_g' g, assembled
        from one explicit SX Hessian per stage function mapped over its intervals.

        Each stage couples only (z_k, z_{k+1}, u_k), which are ordered as in x, so the upper
        triangle of every block lands in the upper triangle of the global Hessian.
        """
        problem, nv = self.problem, self.problem.exo.model.nv
        n, nz = problem.knots, 2 * nv
        x = ca.MX.sym("x", self.x.numel())
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.g.numel())
        z = ca.reshape(x[: nz * (n + 1)], nz, n + 1)
        rows, cols, blocks = [], [], []
        x_offset, g_offset = nz * (n + 1), 0
        for key in self.keys:
            function, idx = self.functions[key], self.indices[key]
            nu, count = function.nu, len(idx)
            u = ca.reshape(x[x_offset : x_offset + nu * count], nu, count)
            ng = function.function.size1_out(0)
            mu = ca.reshape(lam_g[g_offset : g_offset + ng * count], ng, count)
            hessian = self.evaluators[key][2]
            local = hessian.sparsity_out(0)
            block = hessian.map(count, MAP)(
                z[:, idx],
                z[:, [k + 1 for k in idx]],
                u,
                ca.DM(self.params[key]),
                lam_f * problem.time_step_s,
                mu,
            )
            for j, k in enumerate(idx):
                index = np.concatenate(
                    [np.arange(k * nz, (k + 2) * nz), x_offset + j * nu + np.arange(nu)]
                )
                r, c = local.get_triplet()
                rows.append(index[r])
                cols.append(index[c])
            blocks.append(block.nz[:])
            x_offset += nu * count
            g_offset += ng * count
        terminal = self._terminal_hessian()
        r, c = terminal.sparsity_out(0).get_triplet()
        rows.append(n * nz + np.asarray(r))
        cols.append(n * nz + np.asarray(c))
        blocks.append(terminal(z[:, -1], lam_f).nz[:])
        rows_all, cols_all = np.concatenate(rows), np.concatenate(cols)
        size = self.x.numel()
        pattern = ca.Sparsity.triplet(size, size, rows_all.tolist(), cols_all.tolist())
        flat = np.ravel_multi_index((cols_all, rows_all), (size, size))  # column-major
        # the pattern's nonzeros are its column-major linear indices, sorted: each block
        # entry's place among them
        order = np.searchsorted(
            np.ravel_multi_index(pattern.get_triplet()[::-1], (size, size)), flat
        )
        scatter = ca.DM(
            ca.Sparsity.triplet(pattern.nnz(), len(flat), order.tolist(), list(range(len(flat)))),
            1.0,
        )
        values = ca.mtimes(scatter, ca.vertcat(*blocks))
        hess = ca.MX(pattern, values)
        return ca.Function(
            "hess_lag",
            [x, ca.MX.sym("p", 0), lam_f, lam_g],
            [hess],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        )

    def jacobian_function(self) -> ca.Function:
        """jac_g(x, p) -> (g, dg/dx), from one explicit SX Jacobian per stage function."""
        problem, nv = self.problem, self.problem.exo.model.nv
        n, nz = problem.knots, 2 * nv
        x = ca.MX.sym("x", self.x.numel())
        z = ca.reshape(x[: nz * (n + 1)], nz, n + 1)
        rows, cols, blocks, values = [], [], [], []
        x_offset, g_offset = nz * (n + 1), 0
        for key in self.keys:
            function, idx = self.functions[key], self.indices[key]
            nu, count = function.nu, len(idx)
            u = ca.reshape(x[x_offset : x_offset + nu * count], nu, count)
            jacobian = self.evaluators[key][0]
            ng = function.function.size1_out(0)
            local_r, local_c = jacobian.sparsity_out(1).get_triplet()
            g, jac = jacobian.map(count, MAP)(
                z[:, idx], z[:, [k + 1 for k in idx]], u, ca.DM(self.params[key])
            )
            for j, k in enumerate(idx):
                index = np.concatenate(
                    [np.arange(k * nz, (k + 2) * nz), x_offset + j * nu + np.arange(nu)]
                )
                rows.append(g_offset + j * ng + np.asarray(local_r))
                cols.append(index[local_c])
            values.append(ca.vec(g))
            blocks.append(jac.nz[:])
            x_offset += nu * count
            g_offset += ng * count
        jerk_rows, jerk_cols, jerk_values = self.jerk.triplets()  # constant: linear rows
        rows.append(g_offset + jerk_rows)
        cols.append(jerk_cols)
        blocks.append(ca.DM(jerk_values))
        values.append(ca.mtimes(self.jerk.matrix, x[: nz * (n + 1)]))
        rows_all, cols_all = np.concatenate(rows), np.concatenate(cols)
        pattern = ca.Sparsity.triplet(
            self.g.numel(), self.x.numel(), rows_all.tolist(), cols_all.tolist()
        )
        shape = (self.g.numel(), self.x.numel())
        flat = np.ravel_multi_index((cols_all, rows_all), shape[::-1])
        order = np.searchsorted(
            np.ravel_multi_index(pattern.get_triplet()[::-1], shape[::-1]), flat
        )  # as in hessian_function
        permutation = ca.DM(
            ca.Sparsity.triplet(pattern.nnz(), len(flat), order.tolist(), list(range(len(flat)))),
            1.0,
        )
        jac_g = ca.MX(pattern, ca.mtimes(permutation, ca.vertcat(*blocks)))
        return ca.Function(
            "jac_g",
            [x, ca.MX.sym("p", 0)],
            [ca.vertcat(*values), jac_g],
            ["x", "p"],
            ["g", "jac_g_x"],
        )

    def gradient_function(self) -> ca.Function:
        """grad_f(x, p) -> (f, df/dx), from one explicit SX cost gradient per stage function
        mapped over its intervals (CasADi's own reverse mode through the mapped functions
        is what it replaces)."""
        problem, nv = self.problem, self.problem.exo.model.nv
        n, nz, dt = problem.knots, 2 * nv, problem.time_step_s
        x = ca.MX.sym("x", self.x.numel())
        z = ca.reshape(x[: nz * (n + 1)], nz, n + 1)
        rows, blocks, costs = [], [], []
        x_offset = nz * (n + 1)
        for key in self.keys:
            function, idx = self.functions[key], self.indices[key]
            nu, count = function.nu, len(idx)
            u = ca.reshape(x[x_offset : x_offset + nu * count], nu, count)
            cost, gradient = self.evaluators[key][1].map(count, MAP)(
                z[:, idx], z[:, [k + 1 for k in idx]], u, ca.DM(self.params[key])
            )
            for j, k in enumerate(idx):
                rows.append(
                    np.concatenate(
                        [np.arange(k * nz, (k + 2) * nz), x_offset + j * nu + np.arange(nu)]
                    )
                )
            costs.append(ca.sum2(cost))
            blocks.append(dt * ca.vec(gradient))
            x_offset += nu * count
        terminal_cost, terminal_gradient = self._terminal_gradient()(z[:, -1])
        rows.append(n * nz + np.arange(nz))
        blocks.append(terminal_gradient)
        rows_all = np.concatenate(rows)
        # each block entry lands on its variable's row; entries of one variable add up
        scatter = ca.DM(
            ca.Sparsity.triplet(
                self.x.numel(), len(rows_all), rows_all.tolist(), list(range(len(rows_all)))
            ),
            1.0,
        )
        return ca.Function(
            "grad_f",
            [x, ca.MX.sym("p", 0)],
            [dt * sum(costs) + terminal_cost, ca.mtimes(scatter, ca.vertcat(*blocks))],
            ["x", "p"],
            ["f", "grad_f_x"],
        )

    def _terminal_gradient(self) -> ca.Function:
        nv = self.problem.exo.model.nv
        z = ca.SX.sym("z", 2 * nv)
        cost = self.terminal(z)
        return ca.Function("terminal_gradient", [z], [cost, ca.gradient(cost, z)], {"cse": True})

    def _terminal_hessian(self) -> ca.Function:
        nv = self.problem.exo.model.nv
        z, scale = ca.SX.sym("z", 2 * nv), ca.SX.sym("s")
        cost = self.terminal(z)
        return ca.Function(
            "terminal_hessian", [z, scale], [ca.triu(ca.hessian(scale * cost, z)[0])], {"cse": True}
        )

    def bounds(self) -> tuple[NDArray, NDArray, NDArray, list[str]]:
        """(lbx, ubx, x0, variable group names) in the layout of ``self.x``."""
        problem, warm, model = self.problem, self.warm, self.problem.exo.model
        nv = model.nv
        lower_z, upper_z, start_z = [], [], []
        groups = []
        for k in range(problem.knots + 1):
            fixed = k == 0
            dq_lo = np.concatenate(
                [np.full(6, -np.inf), model.lowerPositionLimit[7:] - warm.q[k, 7:]]
            )
            dq_hi = np.concatenate(
                [np.full(6, np.inf), model.upperPositionLimit[7:] - warm.q[k, 7:]]
            )
            v_hi = np.concatenate([np.full(6, np.inf), model.velocityLimit[6:]])
            if fixed:
                dq_lo = dq_hi = np.zeros(nv)
                v_lo = v_hi = problem.x0[model.nq :]
            else:
                if k == problem.knots:
                    v_hi = np.minimum(v_hi, FINAL_SPEED_BOUND)
                v_lo = -v_hi
            lower_z.append(np.concatenate([dq_lo, v_lo]))
            upper_z.append(np.concatenate([dq_hi, v_hi]))
            start_z.append(np.concatenate([np.zeros(nv), warm.v[k] if not fixed else v_lo]))
            groups += ["joint ranges"] * nv + ["joint speeds"] * nv
        lower, upper, start = (
            [np.concatenate(lower_z)],
            [np.concatenate(upper_z)],
            [np.concatenate(start_z)],
        )
        effort = (1.0 - TRACKING_TORQUE_RESERVE) * model.effortLimit[6:]
        for key in self.keys:
            nc = len(key)
            for k in self.indices[key]:
                # normal force bounds of the stage (solver.ocp.load_transfer); LOCAL fz
                force_lo, force_hi = np.full(6 * nc, -np.inf), np.full(6 * nc, np.inf)
                for i, name in enumerate(key):
                    force_lo[6 * i + 2], force_hi[6 * i + 2] = self.stages[k].normal_force_n[name]
                lower.append(np.concatenate([-effort, force_lo]))
                upper.append(np.concatenate([effort, force_hi]))
                start.append(
                    np.concatenate(
                        [
                            warm.tau[k],
                            _world_to_local(problem, warm.q[k], warm.contact_wrench[k], key),
                        ]
                    )
                )
                groups += ["torque limits"] * 20 + ["unilateral normal force"] * (6 * nc)
        return np.concatenate(lower), np.concatenate(upper), np.concatenate(start), groups

    def constraint_bounds(self) -> tuple[NDArray, NDArray, list[str]]:
        """(lbg, ubg, row group names) in the layout of ``self.g``: the stage rows, then the
        jerk rows (:mod:`solver.ocp.casadi_jerk`)."""
        return (
            np.concatenate([*(r.lower for r in self.rows), self.jerk.lower]),
            np.concatenate([*(r.upper for r in self.rows), self.jerk.upper]),
            [group for r in self.rows for group in r.groups] + self.jerk.groups,
        )

    def terminal(self, z: ca.MX | ca.SX) -> ca.MX | ca.SX:
        """Terminal terms (no torque) on the last node z_N = (dq_N, v_N)."""
        sym, problem = self.sym, self.problem
        layout = slots(sym.nq, sym.nv)
        neutral_x = np.concatenate([pin.neutral(problem.exo.model), np.zeros(sym.nv)])
        values = slot_values(terminal_terms(problem), layout, neutral_x)
        zs = ca.SX.sym("z", 2 * sym.nv)
        q = sym.integrate(ca.DM(self.warm.q[-1]), zs[: sym.nv])
        cost = slot_cost(sym, layout, ca.DM(values), q, zs[sym.nv :], None)
        return ca.Function("terminal", [zs], [cost])(z)

    def unpack(self, x: NDArray) -> tuple[NDArray, NDArray, NDArray, list[dict]]:
        """(xs (N+1, nq+nv), us (N, 20), world wrenches per interval) of a solution."""
        problem, model = self.problem, self.problem.exo.model
        nv, n = model.nv, problem.knots
        z = x[: 2 * nv * (n + 1)].reshape((n + 1, 2 * nv))
        q = np.array([pin.integrate(model, self.warm.q[k], z[k, :nv]) for k in range(n + 1)])
        offset = 2 * nv * (n + 1)
        tau = np.zeros((n, 20))
        local: list[NDArray] = [np.zeros(0)] * n
        for key in self.keys:
            nu = self.functions[key].nu
            block = x[offset : offset + nu * len(self.indices[key])].reshape((-1, nu))
            offset += block.size
            for row, k in zip(block, self.indices[key], strict=True):
                tau[k], local[k] = row[:20], row[20:]
        wrenches = []
        data = model.createData()
        for k, stage in enumerate(self.stages):
            pin.framesForwardKinematics(model, data, q[k])
            wrenches.append(
                {
                    name: np.concatenate(
                        [
                            data.oMf[problem.exo.frame_id(name)].rotation
                            @ local[k][6 * i : 6 * i + 3],
                            data.oMf[problem.exo.frame_id(name)].rotation
                            @ local[k][6 * i + 3 : 6 * i + 6],
                        ]
                    )
                    for i, name in enumerate(stage.contacts)
                }
            )
        return np.hstack([q, z[:, nv:]]), tau, wrenches


def solve_casadi(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    warm: Trajectory | None = None,
    cache_dir: Path | None = None,
    compiled: bool = True,
    fddp_library: SolutionLibrary | None = None,
) -> Trajectory:
    """Solve with IPOPT from a warm start (the ``fddp`` solution unless given; that fddp
    solve starts from ``fddp_library``'s nearest solution, :mod:`solver.ocp.fddp_library`).

    cache_dir: where the stage functions and their derivatives are kept between solves
    (:mod:`solver.ocp.casadi_cache`); None builds them every time. compiled: with a
    cache_dir, evaluate them as C compiled by gcc instead of CasADi's virtual machine (once
    per cache key, from its second use on, in the background: that solve and the first use
    run on the virtual machine; about 30 s of gcc CPU per contact set). The functions a
    solve builds are written to cache_dir by :func:`solver.ocp.casadi_cache.write_pending`
    (a worker's after each job, else at the next solve's start or at the interpreter's
    exit), not in the solve's time.

    Raises Infeasible naming the most violated constraint group if IPOPT proves the
    constrained problem locally infeasible; SolverFailed naming the constraint group if the
    returned point violates a hard constraint by more than HARD_TOLERANCE (e.g. after
    Maximum_Iterations_Exceeded); JobCancelled if asked to stop. A point within the
    tolerance that IPOPT did not call optimal is returned with converged False. The Table I
    actuator rows are linearised about the warm start (:mod:`solver.ocp.casadi_actuators`)
    and transcribed again around the solution while the exact loop closures exceed them
    (at most MAX_ROUNDS solves; SolverFailed if still exceeded).
    """
    # what an earlier solve of this process left unwritten (a caller that never calls
    # write_pending): at most one solve's functions wait in memory
    write_pending()
    fraction_start = 0.0
    if warm is None:
        warm = fddp_warm_start(problem, on_iteration, should_cancel, fddp_library)
        fraction_start = WARM_START_SHARE
    # the functions it builds are written once the caller has its result (write_pending)
    cache = FunctionCache(cache_dir, compiled=compiled, background=True, defer_writes=True)
    jerk = JerkRows.of(problem)  # the same constant rows in every round
    rounds = 0
    while True:
        rounds += 1
        trajectory = _solve_around(
            problem, warm, cache, jerk, on_iteration, should_cancel, fraction_start
        )
        excess = exact_excess(problem.exo, trajectory.q, trajectory.v, trajectory.tau)
        if excess <= EXACT_TOLERANCE or rounds == MAX_ROUNDS:
            break
        warm = trajectory  # the actuator rows are transcribed again around this solution
    trajectory.stats.extra.update(actuator_rounds=rounds, actuator_exact_excess=excess)
    if excess > EXACT_TOLERANCE:
        raise SolverFailed(
            "casadi",
            f"the Table I actuator rows, linearised {MAX_ROUNDS} times, still leave "
            f"{excess:.3g} (m, rad, N or Nm) of excess at the exact loop closures",
        )
    return trajectory


def _solve_around(
    problem: Problem,
    warm: Trajectory,
    cache: FunctionCache,
    jerk: JerkRows,
    on_iteration: Callable[[Progress], None] | None,
    should_cancel: Callable[[], bool] | None,
    fraction_start: float,
) -> Trajectory:
    """One IPOPT solve of the transcription around ``warm`` (see :func:`solve_casadi`)."""
    check_cancel(should_cancel)
    build_start, build_cpu = time.perf_counter(), time.process_time()
    nlp = _Transcription(problem, warm, cache, jerk)
    check_cancel(should_cancel)
    lbx, ubx, x0, x_groups = nlp.bounds()
    lbg, ubg, g_groups = nlp.constraint_bounds()
    callback = _IterationCallback(
        nlp.x.numel(), nlp.g.numel(), lbg, ubg, on_iteration, should_cancel, fraction_start
    )
    solver = ca.nlpsol(
        "ocp",
        "ipopt",
        {"x": nlp.x, "f": nlp.objective, "g": nlp.g},
        {
            "ipopt": IPOPT_OPTIONS,
            "print_time": False,
            "iteration_callback": callback,
            "hess_lag": nlp.hessian_function(),
            "jac_g": nlp.jacobian_function(),
            "grad_f": nlp.gradient_function(),
        },
    )
    check_cancel(should_cancel)
    start, cpu = time.perf_counter(), time.process_time()
    with _one_blas_thread(), heap_kept():  # MUMPS's factor storage (solver.native.heap)
        result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    elapsed, elapsed_cpu = time.perf_counter() - start, time.process_time() - cpu
    stats = solver.stats()
    if callback.cancelled:
        raise JobCancelled(callback.iteration)
    x_opt = np.asarray(result["x"]).ravel()
    worst = {
        **worst_violations(x_groups, x_opt, lbx, ubx),
        **worst_violations(g_groups, np.asarray(result["g"]).ravel(), lbg, ubg),
    }
    if stats["return_status"] in ("Infeasible_Problem_Detected", "Restoration_Failed"):
        group = max(worst, key=worst.get)
        raise Infeasible(
            group,
            f"IPOPT: {stats['return_status']}; worst violation {worst[group]:.3g} in {group!r}",
        )
    check_hard_constraints(worst, stats["return_status"])
    xs, us, wrenches = nlp.unpack(x_opt)
    return assemble_trajectory(
        problem,
        xs,
        us,
        wrenches,
        backend="casadi",
        converged=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        solve_time_s=elapsed,
        cost=float(result["f"]),
        extra={
            "status": stats["return_status"],
            "build_time_s": start - build_start,
            # CPU time of this process (all its threads; gcc's, a child's, is not in it)
            "build_cpu_s": cpu - build_cpu,
            "solve_cpu_s": elapsed_cpu,
            "warm_start_solve_time_s": warm.stats.solve_time_s,
            "variables": int(nlp.x.numel()),
            "constraints": int(nlp.g.numel()),
            "worst_violation": worst,
            "knots": problem.knots,
        },
    )
