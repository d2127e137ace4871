"""One interval of the casadi transcription as a CasADi SX function, per contact set.

``(z_k, z_{k+1}, u_k, p_k) -> (constraints, running cost)`` with z = (dq, v), u = (tau,
LOCAL sole wrenches) and p the interval's parameters (warm-start configurations, cost-term
slots, contact references, support-polygon half-planes, the actuator rows' linearisation,
the acceleration weight, and the problem's CONSTANTS: body-weight support, friction
slope, CoP box and load-split weights); plus its explicit Jacobian and Lagrangian Hessian,
cached on disk (:mod:`solver.ocp.casadi_cache`). See docs/ocp.md.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from solver import symbolic
from solver.model.harness import Harness
from solver.model.joint_groups import joint_group
from solver.model.support import convex_hull
from solver.ocp import casadi_actuators, casadi_terms, harness_terms
from solver.ocp.casadi_actuators import PARAMETERS as ACTUATOR_PARAMS
from solver.ocp.casadi_actuators import limits as actuator_limits
from solver.ocp.casadi_actuators import linearisation
from solver.ocp.casadi_cache import FunctionCache, Request, package_digest, source_digest
from solver.ocp.casadi_terms import SymbolicModel, slot_cost, slot_values, slots
from solver.ocp.harness_terms import harness_force
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import Stage
from solver.symbolic import FrameContact, contact_residuals
from solver.symbolic.joints import read_tree

STATIC_MARGIN_M = 0.005  # CoM margin inside the double-support polygon
MAX_PLANES = 8  # half-planes of a support polygon (two rectangles: at most 8 hull edges)
# The Jacobian's and Hessian's SX functions are built without common subexpression
# elimination: CasADi's "cse" pass took 4.4 of the 5.1 s of CPU of a stage Hessian's build
# (1.1 of 1.4 s of a Jacobian's) and left 4 % (6 %) fewer operations, with identical outputs
# (docs/ocp.md, "The cold build").
DERIVATIVE_OPTIONS: dict[str, bool] = {"cse": False}
# Problem constants carried in every interval's parameters (not in the cache key), so a new
# support level, friction, CoP margin or wearer weight reuses the built and compiled
# functions: the harness's share of the whole weight [-] (its force is linear in it), the
# friction pyramid's slope friction_share mu / sqrt(2) [-], the CoP box's half-length and
# half-width [m] and the load-split weights of a sole force and moment (``CostWeights``,
# load-scaled).
CONSTANTS = (
    "support",
    "friction_slope",
    "cop_half_length_m",
    "cop_half_width_m",
    "wrench_force_weight",
    "wrench_moment_weight",
)


def support_planes(problem: Problem, stage: Stage) -> NDArray[np.float64]:
    """Half-planes (MAX_PLANES x 3: a_x, a_y, b; a . c <= b) the CoM must satisfy.

    Swing: the stance sole shrunk by ``com_margin_m``; double support: the hull of both soles
    shrunk by STATIC_MARGIN_M. Unused rows are zero (always satisfied, bounds opened).
    """
    planes = np.zeros((MAX_PLANES, 3))
    if stage.com_box_m is not None:
        lower, upper = stage.com_box_m
        box = np.array(
            [[1, 0, upper[0]], [-1, 0, -lower[0]], [0, 1, upper[1]], [0, -1, -lower[1]]],
            dtype=float,
        )
        planes[:4] = box
        return planes
    dims = problem.exo.description.dimensions
    hx, hy = dims.sole_length_m / 2, dims.sole_width_m / 2
    local = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    corners = np.vstack(
        [
            (local @ stage.phase.soles[name].rotation.T + stage.phase.soles[name].translation)[
                :, :2
            ]
            for name in stage.contacts
        ]
    )
    hull = convex_hull(corners)
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    planes[: len(hull)] = np.column_stack(
        [normals, np.einsum("ij,ij->i", normals, hull) - STATIC_MARGIN_M]
    )
    return planes


def node_support_planes(problem: Problem, stages: tuple[Stage, ...], k: int) -> NDArray[np.float64]:
    """Half-planes for node k+1, the node stage k constrains: the smaller polygon of its two
    neighbouring intervals k and k+1, so the node where a swing starts is held to the
    stance sole, not to the double-support hull."""
    if k + 1 < len(stages) and len(stages[k + 1].contacts) < len(stages[k].contacts):
        return support_planes(problem, stages[k + 1])
    return support_planes(problem, stages[k])


def _cache_key(problem: Problem, contacts: tuple[str, ...]) -> str:
    """Everything a stage function depends on besides its parameters: the wearer model
    (``exo.identity``), the contact set, the time step, the sole's size and whether a harness
    pulls at all (support > 0: its force is the CONSTANTS' support times the whole-weight
    harness's; without one the stage has no harness term)."""
    dims = problem.exo.description.dimensions
    constants = (
        contacts,
        problem.time_step_s,
        float(problem.params.body_weight_support) > 0.0,
        dims.sole_length_m,
        dims.sole_width_m,
        MAX_PLANES,
        CONSTANTS,
        ca.__version__,
    )
    return f"{problem.exo.identity}|{constants!r}|{CODE_DIGEST}"


@dataclass(frozen=True)
class Rows:
    """Constraint rows of one interval: names and bounds (landing/polygon rows vary)."""

    groups: tuple[str, ...]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


class StageFunction:
    """One SX function (z0, z1, u, p) -> (g, running cost) per contact configuration."""

    def __init__(
        self, problem: Problem, sym: SymbolicModel, contacts: tuple[str, ...], cache: FunctionCache
    ):
        self.problem, self.contacts, self.sym, self.cache = problem, contacts, sym, cache
        model = problem.exo.model
        nq, nv, nc = model.nq, model.nv, len(contacts)
        self.layout = slots(nq, nv)
        self.nz, self.nu = 2 * nv, 20 + 6 * nc
        self.np = (
            2 * nq
            + sum(s.size for s in self.layout)
            + 18 * nc
            + 3 * MAX_PLANES
            + ACTUATOR_PARAMS
            + len(CONSTANTS)
            + 1  # the stage's acceleration weight (solver.ocp.smoothness)
        )
        self.key = _cache_key(problem, contacts)
        self.function = cache.get(self.key + "|stage", self._build)

    def _build(self) -> ca.Function:
        z0, z1 = ca.SX.sym("z0", self.nz), ca.SX.sym("z1", self.nz)
        u, p = ca.SX.sym("u", self.nu), ca.SX.sym("p", self.np)
        g, cost = self._expressions(self.sym, z0, z1, u, p)
        name = f"stage_{len(self.contacts)}_{self.contacts[0]}"
        return ca.Function(name, [z0, z1, u, p], [g, cost], {"cse": True})

    def _expressions(
        self, sym: SymbolicModel, z0: ca.SX, z1: ca.SX, u: ca.SX, p: ca.SX
    ) -> tuple[ca.SX, ca.SX]:
        problem = self.problem
        nq, nv, dt = sym.nq, sym.nv, problem.time_step_s
        q0 = sym.integrate(p[:nq], z0[:nv])
        q1 = sym.integrate(p[nq : 2 * nq], z1[:nv])
        v0, v1 = z0[nv:], z1[nv:]
        tau, lam = u[:20], u[20:]
        offset = 2 * nq + sum(s.size for s in self.layout)
        cost = slot_cost(sym, self.layout, p[2 * nq : offset], q0, v0, tau)
        tree = read_tree(problem.exo.model)
        dynamics, _ = contact_residuals(
            tree,
            q0,
            v0,
            (v1 - v0) / dt,
            tau,
            lam,
            [FrameContact(name) for name in self.contacts],
            "floating_base",
        )
        constants_at = self.np - 1 - len(CONSTANTS)
        constant = dict(zip(CONSTANTS, ca.vertsplit(p[constants_at : self.np - 1]), strict=True))
        harness = self._harness(q0, constant["support"])
        rows = [sym.difference(sym.integrate(q0, v1 * dt), q1), dynamics - harness]
        holds, lands = [], []
        for i, name in enumerate(self.contacts):
            ref = p[offset + 12 * i : offset + 12 * i + 12]
            rotation, position = ca.reshape(ref[:9], 3, 3), ref[9:]
            holds.append(sym.placement_error(q1, name, rotation, position))
            lands.append(sym.placement_error(q0, name, rotation, position))
        rows += holds + lands + self._contact_limits(lam, constant)
        nc = len(self.contacts)
        planes_at = offset + 18 * nc
        planes = ca.reshape(p[planes_at : planes_at + 3 * MAX_PLANES], MAX_PLANES, 3)
        rows.append(planes[:, :2] @ sym.com_position(q1)[:2] - planes[:, 2])
        rows.append((v1[6:] - v0[6:]) / dt)
        rows += [self._sole_corner_heights(sym, q1, name) for name in self._swinging()]
        actuators_at = planes_at + 3 * MAX_PLANES
        rows += self._actuator_rows(z0, z1, tau, p[actuators_at : actuators_at + ACTUATOR_PARAMS])
        references = p[offset + 12 * nc : offset + 18 * nc]
        force, moment = constant["wrench_force_weight"], constant["wrench_moment_weight"]
        scale = ca.repmat(ca.vertcat(force, force, force, moment, moment, moment), nc, 1)
        cost += 0.5 * ca.sum1(scale * (lam - references) ** 2)
        cost += 0.5 * p[-1] * ca.sumsqr((v1 - v0) / dt)
        return ca.vertcat(*rows), cost

    def _harness(self, q: ca.SX, support: ca.SX) -> ca.SX:
        """The harness's generalised force at q (:mod:`solver.ocp.harness_terms`), so
        eq. (2) reads M a + b = S^T tau + J^T lambda + tau_h: ``support`` (a parameter) times
        the force of a harness carrying the whole weight (``Harness.of`` scales every
        attachment's force by the share); none without support (the key says which)."""
        if float(self.problem.params.body_weight_support) == 0.0:
            return ca.SX.zeros(self.problem.exo.model.nv, 1)
        return support * harness_force(self.problem.exo, Harness.of(self.problem.exo, 1.0), q)

    def _actuator_rows(self, z0: ca.SX, z1: ca.SX, tau: ca.SX, linear: ca.SX) -> list[ca.SX]:
        """Table I rows through the linearised loop closures (:mod:`casadi_actuators`):
        actuator positions and speeds at node k+1, forces over the interval (with their
        first-order term in node k's joints)."""
        nv = self.problem.exo.model.nv
        position, jacobian = linear[:20], ca.reshape(linear[20:420], 20, 20)
        force_map = ca.reshape(linear[420:820], 20, 20)
        derivative = ca.reshape(linear[820:1220], 20, 20)
        return [
            position + jacobian @ z1[6:nv],
            jacobian @ z1[nv + 6 :],
            force_map @ tau + derivative @ z0[6:nv],
        ]

    def _swinging(self) -> tuple[str, ...]:
        return tuple(name for name in BOTH_FEET if name not in self.contacts)

    def _sole_corner_heights(self, sym: SymbolicModel, q: ca.SX, frame: str) -> ca.SX:
        """Heights [m] of the four sole-plate corners of ``frame`` at q."""
        dims = self.problem.exo.description.dimensions
        hx, hy = dims.sole_length_m / 2, dims.sole_width_m / 2
        rotation, position = sym.placement[frame](q)
        corners = [(sx * hx, sy * hy) for sx in (1, -1) for sy in (1, -1)]
        return ca.vertcat(
            *[position[2] + rotation[2, 0] * x + rotation[2, 1] * y for x, y in corners]
        )

    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
        """(z0, z1, u, p, w = (z0, z1, u)) as SX symbols of this stage's sizes."""
        z0, z1 = ca.SX.sym("z0", self.nz), ca.SX.sym("z1", self.nz)
        u, p = ca.SX.sym("u", self.nu), ca.SX.sym("p", self.np)
        return z0, z1, u, p, ca.vertcat(z0, z1, u)

    def requests(self) -> list[Request]:
        """The stage function's Jacobian, cost gradient and Lagrangian Hessian as cache
        requests (:meth:`FunctionCache.many`), in that order."""
        name = self.function.name()
        return [
            Request(self.key + "|jacobian", f"jac_{name}", self._build_jacobian),
            Request(self.key + "|gradient", f"grad_{name}", self._build_gradient),
            Request(self.key + "|hessian", f"hess_{name}", self._build_hessian),
        ]

    def _build_jacobian(self) -> ca.Function:
        """(z0, z1, u, p) -> (g, dg/d(z0, z1, u))."""
        z0, z1, u, p, w = self._symbols()
        g, _ = self.function(z0, z1, u, p)
        name = f"jac_{self.function.name()}"
        return ca.Function(name, [z0, z1, u, p], [g, ca.jacobian(g, w)], DERIVATIVE_OPTIONS)

    def _build_gradient(self) -> ca.Function:
        """(z0, z1, u, p) -> (running cost, its gradient w.r.t. (z0, z1, u))."""
        z0, z1, u, p, w = self._symbols()
        _, cost = self.function(z0, z1, u, p)
        name = f"grad_{self.function.name()}"
        return ca.Function(name, [z0, z1, u, p], [cost, ca.gradient(cost, w)], {"cse": True})

    def _build_hessian(self) -> ca.Function:
        """(z0, z1, u, p, sigma, mu) -> triu Hessian of sigma * cost + mu' g w.r.t. (z0, z1, u)."""
        z0, z1, u, p, w = self._symbols()
        sigma, mu = ca.SX.sym("sigma"), ca.SX.sym("mu", self.function.size1_out(0))
        g, cost = self.function(z0, z1, u, p)
        hess = ca.triu(ca.hessian(sigma * cost + ca.dot(mu, g), w)[0])
        name = f"hess_{self.function.name()}"
        return ca.Function(name, [z0, z1, u, p, sigma, mu], [hess], DERIVATIVE_OPTIONS)

    def _contact_limits(self, lam: ca.SX, constant: dict[str, ca.SX]) -> list[ca.SX]:
        """Friction pyramid inside friction_share x mu (inner, so the ratio stays below it)
        and the CoP box cop_margin_m inside every sole edge, per contact (both from the
        CONSTANTS parameters, :meth:`constants`)."""
        mu = constant["friction_slope"]
        hx, hy = constant["cop_half_length_m"], constant["cop_half_width_m"]
        friction, cop = [], []
        for i in range(len(self.contacts)):
            fx, fy, fz, mx, my = (lam[6 * i + j] for j in range(5))
            friction.append(ca.vertcat(fx - mu * fz, -fx - mu * fz, fy - mu * fz, -fy - mu * fz))
            cop.append(ca.vertcat(mx - hy * fz, -mx - hy * fz, my - hx * fz, -my - hx * fz))
        return friction + cop

    def rows(self, landing: tuple[bool, ...], walk: bool, planes: NDArray) -> Rows:
        """Row names and bounds of one interval."""
        nv, nc = self.problem.exo.model.nv, len(self.contacts)
        groups = ["integration"] * nv + ["dynamics eq. (2)"] * nv + ["contact"] * (6 * nc)
        lower = [np.zeros(2 * nv + 6 * nc)]
        upper = [np.zeros(2 * nv + 6 * nc)]
        for lands in landing:
            groups += ["contact"] * 6
            lower.append(np.zeros(6) if lands else np.full(6, -np.inf))
            upper.append(np.zeros(6) if lands else np.full(6, np.inf))
        groups += ["friction cone"] * (4 * nc) + ["centre of pressure in sole"] * (4 * nc)
        lower.append(np.full(8 * nc, -np.inf))
        upper.append(np.zeros(8 * nc))
        used = walk & np.any(planes[:, :2] != 0.0, axis=1)
        groups += ["CoM in support polygon"] * MAX_PLANES
        lower.append(np.full(MAX_PLANES, -np.inf))
        upper.append(np.where(used, 0.0, np.inf))
        params = self.problem.params
        bound = np.array(
            [params.max_acceleration(joint_group(n)) for n in self.problem.exo.joint_names]
        )
        groups += ["joint acceleration"] * len(bound)
        lower.append(-bound)
        upper.append(bound)
        swinging = 4 * len(self._swinging())
        groups += ["swinging sole above the floor"] * swinging
        lower.append(np.zeros(swinging))
        upper.append(np.full(swinging, np.inf))
        act_lower, act_upper, act_speed, act_force = actuator_limits()
        groups += ["actuator range (Table I)"] * 20 + ["actuator speed (Table I)"] * 20
        groups += ["actuator force (Table I)"] * 20
        lower += [act_lower, -act_speed, -act_force]
        upper += [act_upper, act_speed, act_force]
        return Rows(tuple(groups), np.concatenate(lower), np.concatenate(upper))

    def parameters(
        self,
        stage: Stage,
        q_ws0: NDArray,
        q_ws1: NDArray,
        tau_ws: NDArray,
        neutral_x: NDArray,
        planes: NDArray,
    ) -> NDArray:
        """Numeric parameter vector of one interval (the actuator rows linearised about the
        warm-start nodes q_ws0, q_ws1 and the interval's warm-start torques tau_ws)."""
        refs = [
            np.concatenate(
                [
                    stage.phase.soles[name].rotation.ravel(order="F"),
                    stage.phase.soles[name].translation,
                ]
            )
            for name in self.contacts
        ]
        wrenches = [_local(stage, name, stage.wrench_reference[name]) for name in self.contacts]
        return np.concatenate(
            [
                q_ws0,
                q_ws1,
                slot_values(stage.terms, self.layout, neutral_x),
                *refs,
                *wrenches,
                planes.ravel(order="F"),
                linearisation(self.problem.exo, q_ws0, q_ws1, tau_ws),
                self.constants(),
                [stage.acceleration_weight],
            ]
        )

    def constants(self) -> NDArray[np.float64]:
        """The problem's CONSTANTS, in their order."""
        dims = self.problem.exo.description.dimensions
        params = self.problem.params
        weights = self.problem.weights  # contact_wrench_scale() is (f, f, f, m, m, m)
        return np.array(
            [
                float(params.body_weight_support),
                params.friction_share * float(params.friction_coefficient) / np.sqrt(2.0),
                dims.sole_length_m / 2 - params.cop_margin_m,
                dims.sole_width_m / 2 - params.cop_margin_m,
                weights.contact_force,
                weights.contact_moment,
            ]
        )


def _local(stage: Stage, frame: str, wrench: NDArray) -> NDArray[np.float64]:
    """A world-aligned wrench at a sole centre in the sole's LOCAL axes (its placement in the
    phase), the axes of the transcription's contact wrenches."""
    rotation = stage.phase.soles[frame].rotation
    return np.concatenate([rotation.T @ wrench[:3], rotation.T @ wrench[3:]])


# The source of the code that builds the stage functions, read once when this module is
# imported: the key names the code this process runs, so a source edit on disk while a worker
# runs (a deployment) cannot save functions the old code built under the new code's key.
CODE_DIGEST = source_digest(
    sys.modules[__name__], casadi_terms, harness_terms, casadi_actuators
) + package_digest(symbolic)
