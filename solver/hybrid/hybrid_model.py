"""The full series-parallel hybrid model: explicit loop closures, both kinematic directions.

A `HybridModel` holds the spanning tree (122 joints: the paper's 148 less the idle degrees of
freedom no constraint fixes, see docs/hybrid-model.md), its compiled real-time cycle
(`realtime_cycle`: resolution, checks and dynamics in one C call) and the CasADi functions of
forward kinematics and the implicit constraints; `solver.hybrid.build` assembles and compiles
one. Units: m and rad for positions, N and Nm for forces.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from solver.hybrid import realtime_cycle as cycle
from solver.hybrid.compiled import CompiledFunction
from solver.hybrid.errors import (
    ActuatorOutOfRange,
    AssemblyModeError,
    HybridModelError,
    InvalidInput,
    LoopClosureError,
    NearSingularity,
    OutOfRange,
    UnknownFrame,
)
from solver.hybrid.input_checks import is_fast_vector as _fast
from solver.hybrid.input_checks import real_vector as _vector
from solver.hybrid.realtime_cycle import CompiledCycle
from solver.hybrid.spanning_tree import SpanningTree, to_pinocchio, to_urdf
from solver.hybrid.spine_stewart import SPINE_MAX_CONDITION
from solver.model import ExoModel
from solver.model.limits import actuators, independent_joint_names, joint_range

RESIDUAL_TOLERANCE_M = 1e-12  # ||phi|| per submechanism accepted as closed
MAX_ITERATIONS = 30
CONTINUATION_STEPS = 8  # actuator-space steps of the cold-start forward kinematics
WARM_START_RADIUS = 0.05  # m or rad: farther than this, start from the design configuration


@dataclass(frozen=True)
class Resolution:
    """Spanning-tree motion q, qd, qdd (spanning_tree.urdf joint order), m/rad and rates."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


_ZERO = np.zeros(20)
_ZERO.flags.writeable = False


def _lumped_armature(tree_model: pin.Model, exo_model: pin.Model) -> np.ndarray:
    """The spanning tree's armature (nv): the tree abstraction's, on the same independent
    joints, zero elsewhere (the drives' reflected inertia lumped where
    :mod:`solver.model.drives` puts it, so u = P tau_q holds it as the OCP's dynamics do)."""
    armature = np.zeros(tree_model.nv)
    for name in independent_joint_names():
        tree_dof = tree_model.joints[tree_model.getJointId(name)].idx_v
        armature[tree_dof] = exo_model.armature[exo_model.joints[exo_model.getJointId(name)].idx_v]
    return armature


class HybridModel:
    """Spanning tree + cut joints of the exoskeleton, with real-time explicit constraints.

    Holds the last converged configuration as the warm start of the next call, so calls
    along a trajectory cost one Newton step per numerical submechanism. Not thread-safe.
    """

    def __init__(
        self,
        exo: ExoModel,
        tree: SpanningTree,
        functions: dict[str, CompiledFunction],
        library: Path,
    ):
        self.exo = exo
        self.tree = tree
        self.urdf = to_urdf(tree)
        self.model = to_pinocchio(self.urdf)
        self.model.armature = _lumped_armature(self.model, exo.model)
        self.data = self.model.createData()
        self.library = library
        self.joint_names: tuple[str, ...] = tuple(self.model.names[2:])
        self.independent_names = independent_joint_names()
        self.actuator_specs = actuators()
        self.actuator_names = tuple(a.name for a in self.actuator_specs)
        self._y_lower = np.array([joint_range(n).lower for n in self.independent_names])
        self._y_upper = np.array([joint_range(n).upper for n in self.independent_names])
        self._a_lower = np.array([a.lower for a in self.actuator_specs])
        self._a_upper = np.array([a.upper for a in self.actuator_specs])
        position = {name: i for i, name in enumerate(self.joint_names)}
        self.independent_index = np.array([position[n] for n in self.independent_names])
        actuated = [j for sub in tree.submechanisms for j in sub.actuated]
        self.actuated_index = np.array([position[n] for n in actuated])
        self._forward = functions["forward_step"]
        self._implicit = functions["implicit"]
        self.cycle = CompiledCycle(library, self.model)
        f = self.cycle.f
        f["y_lower"][:], f["y_upper"][:] = self._y_lower, self._y_upper
        f["act_lower"][:], f["act_upper"][:] = self._a_lower, self._a_upper
        self._fext_touched: set[int] = set()
        self._fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            self._fext.append(pin.Force.Zero())
        self._fixed_base = (np.array([0, 0, 0, 0, 0, 0, 1.0]), np.zeros(6), np.zeros(6))
        self._motion = (np.zeros(self.model.nq), np.zeros(self.model.nv), np.zeros(self.model.nv))
        design = self._cycle(_ZERO, _ZERO, _ZERO, check_mode=False)  # from q = 0
        f["q_design"][:] = design["q"]
        self._q_design = f["q_design"]
        self._spine_mode = float(np.sign(design["spine_mode"][0]))  # sign(det J), as built
        f["spine_sign"][0] = self._spine_mode
        self.frame_ids: dict[str, int] = {}  # frame name -> index (Pinocchio's first)
        for k, frame in enumerate(self.model.frames):
            self.frame_ids.setdefault(frame.name, k)
        wrench = f["wrench"]
        self.wrench_rows = [wrench[6 * k : 6 * k + 6] for k in range(len(self.model.frames))]

    @property
    def last_iterations(self) -> int:
        """Newton rounds of the last resolution (every numerical submechanism takes each)."""
        return int(self.cycle.f["iterations"][0])

    # -- counts -------------------------------------------------------------------------
    @property
    def submechanisms(self) -> tuple:
        """The seven submechanisms S1..S7."""
        return self.tree.submechanisms

    def counts(self) -> dict[str, int]:
        """n (spanning-tree joints), n_c (constraints), m (independent), p (actuated)."""
        return {
            "spanning_tree_joints": len(self.joint_names),
            "constraints": sum(s.constraint_count for s in self.submechanisms),
            "independent": len(self.independent_names),
            "actuated": len(self.actuator_names),
        }

    @property
    def independent_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Table II lower and upper bounds of y (m or rad), tree-abstraction order."""
        return self._y_lower.copy(), self._y_upper.copy()

    # -- input checks -------------------------------------------------------------------
    def check_independent(self, y: object, name: str = "y") -> np.ndarray:
        """``y`` as an array of 20, raising OutOfRange outside Table II."""
        # one vectorised test on the fast path; NaN fails it too and is diagnosed below
        if (
            isinstance(y, np.ndarray)
            and y.dtype == np.float64
            and y.shape == (20,)
            and ((y >= self._y_lower) & (y <= self._y_upper)).all()
        ):
            return y
        y = _vector(name, y, 20)
        if ((y >= self._y_lower) & (y <= self._y_upper)).all():
            return y
        i = int(np.flatnonzero((y < self._y_lower) | (y > self._y_upper))[0])
        raise OutOfRange(
            self.independent_names[i], float(y[i]), float(self._y_lower[i]), float(self._y_upper[i])
        )

    def check_actuators(self, act: np.ndarray) -> None:
        """Raise ActuatorOutOfRange if any actuator position lies outside Table I."""
        if ((act >= self._a_lower) & (act <= self._a_upper)).all():
            return
        i = int(np.flatnonzero(~((act >= self._a_lower) & (act <= self._a_upper)))[0])
        raise ActuatorOutOfRange(
            self.actuator_names[i], float(act[i]), float(self._a_lower[i]), float(self._a_upper[i])
        )

    # -- explicit constraints -----------------------------------------------------------
    def load_motion(self, y: object, yd: object, ydd: object) -> None:
        """Write y, yd, ydd (m, rad and rates) into the compiled cycle's input buffers.

        float64 arrays of shape (20,) are copied as they are (the C checks Table II and
        finiteness, `diagnose_motion` names what is wrong); anything else is validated here.
        """
        f = self.cycle.f
        if _fast(y) and _fast(yd) and _fast(ydd):
            f["y"][:], f["yd"][:], f["ydd"][:] = y, yd, ydd
            return
        y = self.check_independent(y)
        f["y"][:], f["yd"][:], f["ydd"][:] = y, _vector("yd", yd, 20), _vector("ydd", ydd, 20)

    def diagnose_motion(self, y: object, yd: object, ydd: object) -> None:
        """Raise the error the Python checks give for y, yd, ydd (after the C found one)."""
        self.check_independent(y)
        _vector("yd", yd, 20)
        _vector("ydd", ydd, 20)

    def raise_status(self, status: int) -> None:
        """Raise the typed error for a `hy_cycle` status other than OK (INVALID: after
        `diagnose_motion` or its floating-base counterpart found nothing)."""
        fail = self.cycle.f["fail"]
        spine = self.submechanisms[0].name
        if status == cycle.LOOP_CLOSURE:
            raise LoopClosureError(
                self.submechanisms[int(fail[0])].name,
                float(fail[1]),
                int(fail[2]),
                RESIDUAL_TOLERANCE_M,
            )
        if status == cycle.ACTUATOR:
            i = int(fail[0])
            raise ActuatorOutOfRange(
                self.actuator_names[i],
                float(fail[1]),
                float(self._a_lower[i]),
                float(self._a_upper[i]),
            )
        determinant, condition = self.cycle.f["spine_mode"]
        if status == cycle.ASSEMBLY_MODE:
            raise AssemblyModeError(spine, float(determinant), self._spine_mode)
        if status == cycle.NEAR_SINGULARITY:
            raise NearSingularity(spine, float(condition), SPINE_MAX_CONDITION)
        if status == cycle.INVALID:  # only if the C and the Python checks disagreed
            raise HybridModelError("the compiled cycle refused inputs the Python checks accept")
        raise HybridModelError(f"the compiled cycle returned the unknown status {status}")

    def _cycle(
        self,
        y: object,
        yd: object,
        ydd: object,
        check_actuators: bool = False,
        check_mode: bool = True,
    ) -> dict[str, np.ndarray]:
        """Warm-started resolution from the last solution (or the design configuration).

        One call of the compiled cycle (`realtime_cycle`): Newton per submechanism until
        ||phi|| <= RESIDUAL_TOLERANCE_M, at most MAX_ITERATIONS steps, else
        LoopClosureError; farther than WARM_START_RADIUS from the last solution it starts
        from the design configuration. ``check_actuators``: raise ActuatorOutOfRange outside
        Table I (tested first); ``check_mode``: raise AssemblyModeError / NearSingularity if
        the spine pose is in another assembly mode or its twist-Jacobian condition is above
        SPINE_MAX_CONDITION. Returns the cycle's buffers (views, overwritten by the next call).
        """
        self.load_motion(y, yd, ydd)
        flags = (cycle.CHECK_ACTUATORS if check_actuators else 0) | (
            cycle.CHECK_MODE if check_mode else 0
        )
        status = self.cycle(flags)
        if status == cycle.INVALID:
            self.diagnose_motion(y, yd, ydd)
        if status:
            self.raise_status(status)
        return self.cycle.f

    def resolve(
        self,
        y: object,
        yd: object | None = None,
        ydd: object | None = None,
        check_actuators: bool = True,
    ) -> Resolution:
        """q = gamma(y), qd = G yd, qdd = G ydd + g (paper Table I, eqs. 1-3).

        ``y``, ``yd``, ``ydd``: the 20 independent joints in tree-abstraction order (m, rad and
        their rates); q in the joint order of spanning_tree.urdf. Raises OutOfRange outside
        Table II, ActuatorOutOfRange if an actuator would leave Table I, AssemblyModeError or
        NearSingularity for a spine pose the built platform cannot take (another assembly
        mode, or a twist-Jacobian condition above SPINE_MAX_CONDITION), LoopClosureError if a
        loop cannot be closed.
        """
        out = self._cycle(
            y, _ZERO if yd is None else yd, _ZERO if ydd is None else ydd, check_actuators
        )
        return Resolution(out["q"].copy(), out["qd"].copy(), out["qdd"].copy())

    def explicit_constraints(
        self, y: object, yd: object | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, G, g) at ``y``: G = dgamma/dy (n x 20) and g = Gd yd (n), eqs. (2)-(3)."""
        out = self._cycle(y, _ZERO if yd is None else yd, _ZERO)
        return out["q"].copy(), self.last_G.copy(), out["qdd"].copy()

    def implicit_constraints(
        self, q: object, qd: object | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """phi(q) (102, m), K = dphi/dq (102 x n) and k = -Kd qd (102), stacked S1..S7."""
        n = len(self.joint_names)
        f = self._implicit
        f.inputs["q"][:] = _vector("q", q, n)
        f.inputs["qd"][:] = np.zeros(n) if qd is None else _vector("qd", qd, n)
        f()
        return f.outputs["phi"].copy(), f.matrix("K").copy(), f.outputs["k"].copy()

    # -- actuator space -----------------------------------------------------------------
    def actuator_positions(self, y: object) -> np.ndarray:
        """The 20 actuator positions (Table I order; m for linear, rad for rotary)."""
        self.resolve(y)
        return self.cycle.f["act"].copy()

    def actuator_velocities(self, y: object, yd: object) -> np.ndarray:
        """Actuator velocities G_a yd (m/s, rad/s) in Table I order."""
        self.resolve(y, yd)
        return self.cycle.f["act_d"].copy()

    def actuator_map(self, y: object) -> tuple[np.ndarray, np.ndarray]:
        """(actuator positions, d(actuator positions)/dy) without the Table I range check:
        an optimiser linearising about a point slightly past a stroke needs the excess."""
        self.resolve(y, check_actuators=False)
        return self.cycle.f["act"].copy(), self.last_G[self.actuated_index, :].copy()

    def actuator_jacobian(self, y: object) -> np.ndarray:
        """d(actuator positions)/dy, 20 x 20, block-diagonal over S1..S7."""
        self.resolve(y)
        return self.last_G[self.actuated_index, :].copy()

    def independent_from_actuators(
        self, actuator_positions: object, y_guess: object | None = None
    ) -> np.ndarray:
        """Forward kinematics: the 20 independent joints from measured actuator positions.

        Newton on phi(q) = 0 with the actuated joints fixed and each step limited to
        FORWARD_MAX_STEP per joint, from ``y_guess`` (the last measured state, one or two
        iterations) or, without a guess, by continuation in actuator space from the design
        configuration. Raises ActuatorOutOfRange outside Table I, LoopClosureError when the
        mechanism cannot be assembled, OutOfRange if the result leaves Table II, and
        AssemblyModeError or NearSingularity if Newton landed in another assembly mode of the
        spine or next to a singularity (where the answer cannot be trusted).
        """
        act = _vector("actuator_positions", actuator_positions, 20)
        self.check_actuators(act)
        if y_guess is not None:
            guess = self.check_independent(y_guess, "y_guess")
            start = self._cycle(guess, _ZERO, _ZERO, check_mode=False)["q"].copy()
            q = self._forward_solve(act, start)
        else:
            # continuation from the design configuration keeps the assembly mode of every
            # submechanism (a Stewart platform's forward kinematics has many solutions)
            q = self._q_design.copy()
            design_act = self._q_design[self.actuated_index]
            for fraction in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
                q = self._forward_solve(design_act + fraction * (act - design_act), q)
        y = self.check_independent(
            q[self.independent_index].copy(), "independent joints from actuators"
        )
        self._cycle(y, _ZERO, _ZERO)  # the spine's assembly-mode and conditioning test
        return y

    def _forward_solve(self, act: np.ndarray, q_start: np.ndarray) -> np.ndarray:
        """Newton with the actuated joints fixed at ``act`` from ``q_start``; returns q."""
        f = self._forward
        f.inputs["act"][:], f.inputs["q_warm"][:] = act, q_start
        f()
        iterations = 1
        while not f.outputs["residual"].max() <= RESIDUAL_TOLERANCE_M:  # NaN stays in the loop
            if iterations >= MAX_ITERATIONS or not np.all(np.isfinite(f.outputs["residual"])):
                worst = int(np.nanargmax(np.nan_to_num(f.outputs["residual"], nan=np.inf)))
                raise LoopClosureError(
                    self.submechanisms[worst].name,
                    float(f.outputs["residual"][worst]),
                    iterations,
                    RESIDUAL_TOLERANCE_M,
                )
            f.inputs["q_warm"][:] = f.outputs["q"]
            f()
            iterations += 1
        # one more step: the residual tolerance is on m of leg, the result is wanted to
        # 1e-9 rad of joint after the mechanism's gain, and a closed step is nearly free
        f.inputs["q_warm"][:] = f.outputs["q"]
        f()
        return f.outputs["q"].copy()

    # -- dynamics -----------------------------------------------------------------------
    @property
    def last_G(self) -> np.ndarray:
        """G (n x 20) of the last resolution, a view of the real-time buffer."""
        return self.cycle.matrix("G", len(self.joint_names))

    @property
    def last_P(self) -> np.ndarray:
        """P = G_a^-T G^T (20 x n) of the last resolution: u = P tau_q (virtual power)."""
        return self.cycle.matrix("P", 20)

    def external_forces(self, wrenches: dict[str, object] | None) -> pin.StdVec_Force:
        """Per-joint forces for `pinocchio.rnea` from wrenches in their frames (LOCAL).

        ``wrenches``: frame name -> (force N, torque Nm) acting on the robot, expressed in
        that frame. Returns a reused buffer, overwritten by the next call.
        """
        fext = self._fext
        for joint in self._fext_touched:
            fext[joint] = pin.Force.Zero()
        self._fext_touched.clear()
        if wrenches is not None and not isinstance(wrenches, Mapping):
            raise InvalidInput(
                "contact_wrenches",
                f"expected a mapping of frame name -> wrench, got {type(wrenches).__name__}",
            )
        for name, wrench in (wrenches or {}).items():
            if not isinstance(name, str):
                raise InvalidInput("contact_wrenches", f"frame names must be strings, got {name!r}")
            if not self.model.existFrame(name):
                raise UnknownFrame(name)
            frame = self.model.frames[self.model.getFrameId(name)]
            force = frame.placement.act(
                pin.Force(_vector(f"contact_wrenches[{name!r}]", wrench, 6))
            )
            fext[frame.parentJoint] = fext[frame.parentJoint] + force
            self._fext_touched.add(frame.parentJoint)
        return fext

    def tree_motion(
        self,
        y: object,
        yd: object,
        ydd: object,
        base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full (free-flyer + spanning-tree) q, v, a for Pinocchio, in reused buffers.

        ``base``: free-flyer (q: xyz + quaternion xyzw, v, a: 6 in the base frame); default
        the fixed, upright pelvis. The arrays are overwritten by the next call.
        """
        out = self._cycle(y, yd, ydd, True)
        q, v, a = self._motion
        for buffer, base_part, tree_part in zip(
            self._motion, base or self._fixed_base, (out["q"], out["qd"], out["qdd"]), strict=True
        ):
            np.copyto(buffer[: len(base_part)], base_part)
            np.copyto(buffer[len(base_part) :], tree_part)
        return q, v, a

    @property
    def fixed_base(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Base q (identity placement), v and a (zero) of the fixed-base variant."""
        return self._fixed_base
