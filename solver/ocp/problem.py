"""Backend-independent optimal control problems of the three motions (paper Sec. III).

A :class:`Problem` holds the initial state, the contact schedule and, per phase, the targets
of the paper's cost terms: CoM at the phase end, posture q_ref(t_N), swing-foot reference.
Building is separate from solving: ``solve(build_sit_problem(exo, SitParams()))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel, posture
from solver.ocp.costs import DEFAULT_WEIGHTS, CostWeights
from solver.ocp.params import MotionKind, Params, SitParams, StandParams, WalkParams
from solver.ocp.profiles import lift_profile, smooth_step
from solver.ocp.schedule import BOTH_FEET, PhaseSpec, sit_schedule, walk_schedule
from solver.ocp.start import start_configuration
from solver.ocp.targets import PostureTarget, solve_posture

# Sitting and standing move mainly the prismatic knees and the hips (paper Sec. IV-B-1):
# the reference posture weighs their deviation least.
SIT_JOINT_WEIGHTS = {
    f"{side}_{kind}": weight
    for side in ("right", "left")
    for kind, weight in (("knee", 0.05), ("hip_pitch", 0.3))
}


# A static walk shifts the CoM with the legs (hip and ankle roll), not by sliding the backpack
# on the spine: large spine offsets drive the Stewart actuators past their Table I stroke
# although every spine joint is inside Table II.
WALK_JOINT_WEIGHTS = {
    name: 50.0
    for name in ("spine_x", "spine_y", "spine_z", "spine_roll", "spine_pitch", "spine_yaw")
}


# Sit and stand (one double-support phase, no lift-off) are smooth from their minimum-jerk
# references alone (peak hip jerk about 1 rad/s^3); the acceleration cost that removes the
# walk's lift-off zig-zag only held them short of their final posture (0.024-0.12 rad).
SINGLE_PHASE_WEIGHTS = replace(DEFAULT_WEIGHTS, smoothness=0.1)


@dataclass(frozen=True)
class Phase:
    """A phase with its targets.

    com_target_m: CoM at the phase end [m]; posture_target: q_ref(t_N) (nq);
    soles: world placement of every sole at the phase end (contacts are held there);
    swing_reference_m: (knots, 3) swing-sole position at the end of each interval [m].
    """

    spec: PhaseSpec
    com_target_m: NDArray[np.float64]
    posture_target: NDArray[np.float64]
    soles: dict[str, pin.SE3]
    swing_reference_m: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class Problem:
    """A motion as an OCP: x0, time step in [s], phases with targets, cost weights.

    tuned_weights: the weights as tuned on the bare robot; ``weights``, which the backends
    use, are those for this problem's load (:meth:`CostWeights.for_load`).
    """

    kind: MotionKind
    exo: ExoModel
    params: Params
    x0: NDArray[np.float64]
    phases: tuple[Phase, ...]
    tuned_weights: CostWeights = DEFAULT_WEIGHTS
    extra_targets: dict[str, Any] = field(default_factory=dict)

    @property
    def load_ratio(self) -> float:
        """The weight the soles carry over the bare robot's: (1 - s) (m_robot + m_wearer) /
        m_robot, s the body-weight support (1 for the bare robot without support)."""
        total_kg = self.exo.total_mass_kg()
        wearer = self.exo.wearer
        robot_kg = total_kg - (wearer.body_mass_kg if wearer is not None else 0.0)
        return (1.0 - float(self.params.body_weight_support)) * total_kg / robot_kg

    @property
    def weights(self) -> CostWeights:
        """The cost weights of this problem: the tuned ones scaled for its load."""
        return self.tuned_weights.for_load(self.load_ratio)

    @property
    def time_step_s(self) -> float:
        """Shooting interval in [s]."""
        return float(self.params.time_step_s)

    @property
    def knots(self) -> int:
        """Number of shooting intervals N."""
        return sum(phase.spec.knots for phase in self.phases)

    def time_grid_s(self) -> NDArray[np.float64]:
        """Node times t_0..t_N in [s]."""
        return np.arange(self.knots + 1) * self.time_step_s

    def phase_of_knot(self) -> tuple[Phase, ...]:
        """The phase each of the N intervals belongs to."""
        return tuple(phase for phase in self.phases for _ in range(phase.spec.knots))

    def targets(self) -> dict[str, Any]:
        """JSON-ready targets the validation compares a trajectory with."""
        last = self.phases[-1]
        return {
            "com_initial_m": _com(self.exo, self.x0[: self.exo.model.nq]).tolist(),
            "com_final_m": last.com_target_m.tolist(),
            "soles_initial_m": {
                name: _sole(self.exo, self.x0, name).tolist() for name in BOTH_FEET
            },
            "soles_final_m": {name: p.translation.tolist() for name, p in last.soles.items()},
            "phase_end_com_m": {p.spec.label: p.com_target_m.tolist() for p in self.phases},
            **self.extra_targets,
        }


def _com(exo: ExoModel, q: NDArray) -> NDArray[np.float64]:
    return exo.com_m(q)


def _sole(exo: ExoModel, x: NDArray, name: str) -> NDArray[np.float64]:
    return np.array(exo.frame_placement(x[: exo.model.nq], name).translation)


def _state(exo: ExoModel, q: NDArray) -> NDArray[np.float64]:
    return np.concatenate([q, np.zeros(exo.model.nv)])


def _soles(exo: ExoModel, q: NDArray) -> dict[str, pin.SE3]:
    return {name: exo.frame_placement(q, name).copy() for name in BOTH_FEET}


def _single_phase(
    exo: ExoModel,
    params: SitParams | StandParams,
    q0: NDArray,
    com_target: NDArray,
    nominal: NDArray,
    what: str,
    extra: dict[str, Any],
) -> Problem:
    soles = _soles(exo, q0)
    target = solve_posture(exo, PostureTarget(soles, com_target, nominal, SIT_JOINT_WEIGHTS), what)
    (spec,) = sit_schedule(params)
    phase = Phase(spec, com_target, target, soles)
    return Problem(
        params.kind,
        exo,
        params,
        _state(exo, q0),
        (phase,),
        tuned_weights=SINGLE_PHASE_WEIGHTS,
        extra_targets=extra,
    )


def build_sit_problem(exo: ExoModel, params: SitParams) -> Problem:
    """Sitting: from ``params.start`` (``standing``), lower the CoM by ``com_drop_m`` over
    the fixed feet.

    Raises Infeasible when no posture within Table II reaches the lowered CoM.
    """
    q0 = start_configuration(exo, params)
    com_target = exo.com_m(q0) - np.array([0.0, 0.0, params.com_drop_m])
    return _single_phase(
        exo,
        params,
        q0,
        com_target,
        posture(exo, "sitting"),
        f"CoM drop {params.com_drop_m:g} m",
        {"com_drop_m": params.com_drop_m},
    )


def build_stand_problem(exo: ExoModel, params: StandParams) -> Problem:
    """Standing: from ``params.start`` (``sitting``), raise the CoM (to ``standing`` unless
    ``com_rise_m``); from the measured pose after a stop this is the return to standing."""
    q0 = start_configuration(exo, params)
    q_standing = posture(exo, "standing")
    com_standing = exo.com_m(q_standing)
    com_target = exo.com_m(q0).copy()
    if params.com_rise_m is None:
        com_target = com_standing
    else:
        com_target[2] += params.com_rise_m
    extra = {"posture_final": q_standing.tolist()} if params.com_rise_m is None else {}
    return _single_phase(
        exo, params, q0, com_target, q_standing, f"CoM rise to {com_target[2]:.3f} m", extra
    )


def _over_sole(sole: pin.SE3, com_height_m: float, offset_x_m: float) -> NDArray[np.float64]:
    """CoM target above a sole: its (x, y), moved forward by ``offset_x_m``, at a height."""
    return np.array([sole.translation[0] + offset_x_m, sole.translation[1], com_height_m])


def _swing_reference(start: NDArray, end: NDArray, height_m: float, knots: int) -> NDArray:
    """Swing-sole path: minimum-jerk advance, C2 lift to ``height_m`` at mid-swing
    (:mod:`solver.ocp.profiles`); (knots, 3) in m."""
    s = np.arange(1, knots + 1) / knots
    path = start + np.outer(smooth_step(s), end - start)
    path[:, 2] += height_m * lift_profile(s)
    return path


def build_walk_problem(exo: ExoModel, params: WalkParams) -> Problem:
    """Static walk of ``params.steps`` steps (paper Sec. III-C-2), step-to pattern.

    Each step: a support phase moving the CoM over the stance sole, then a swing phase moving
    the other sole forward by ``step_length_m`` (lifted ``step_height_m``); a last support
    phase re-centres the CoM between the feet. Starts at ``params.start`` (``standing``).
    Raises Infeasible if a stance is unreachable.
    """
    q0 = start_configuration(exo, params)
    com0 = exo.com_m(q0)
    soles = _soles(exo, q0)
    initial_x = float(np.mean([p.translation[0] for p in soles.values()]))
    offset_x = com0[0] - initial_x
    phases: list[Phase] = []
    landings: dict[str, dict[str, Any]] = {}
    for spec in walk_schedule(params):
        what = f"{spec.label} with step length {params.step_length_m:g} m"
        if spec.swing_frame is not None:
            start = soles[spec.swing_frame]
            landing = pin.SE3(
                start.rotation, start.translation + np.array([params.step_length_m, 0.0, 0.0])
            )
            soles = {**soles, spec.swing_frame: landing}
            landings[spec.label] = {
                "frame": spec.swing_frame,
                "position_m": landing.translation.tolist(),
            }
            path = _swing_reference(
                start.translation, landing.translation, params.step_height_m, spec.knots
            )
        else:
            path = None
        if spec.stance_frame is not None:
            com = _over_sole(soles[spec.stance_frame], com0[2], offset_x)
        else:
            centre = np.mean([p.translation for p in soles.values()], axis=0)
            com = np.array([centre[0] + offset_x, centre[1], com0[2]])
        nominal = _shifted(q0, soles, initial_x)
        q_ref = solve_posture(exo, PostureTarget(soles, com, nominal, WALK_JOINT_WEIGHTS), what)
        if spec.swing_frame is not None:
            _check_swing_apex(exo, spec, soles, com, q_ref, start, params.step_height_m, what)
        phases.append(Phase(spec, com, q_ref, dict(soles), path))
    expected = {
        name: (soles[name].translation - p.translation).tolist()
        for name, p in _soles(exo, q0).items()
    }
    return Problem(
        "walk",
        exo,
        params,
        _state(exo, q0),
        tuple(phases),
        extra_targets={
            "sole_advance_m": expected,
            "landing_m": landings,
            "com_margin_m": params.com_margin_m,
        },
    )


def _check_swing_apex(
    exo: ExoModel,
    spec: PhaseSpec,
    soles: dict[str, pin.SE3],
    com_m: NDArray,
    nominal: NDArray,
    start: pin.SE3,
    height_m: float,
    what: str,
) -> None:
    """Raise Infeasible if the mid-swing posture (swing sole at the apex of its reference,
    halfway between lift-off and landing, ``height_m`` up; CoM over the stance sole) violates
    a Table II range or a Table I actuator stroke."""
    landing = soles[spec.swing_frame]
    apex = pin.SE3(
        start.rotation,
        (start.translation + landing.translation) / 2 + np.array([0.0, 0.0, height_m]),
    )
    apex_soles = {spec.stance_frame: soles[spec.stance_frame], spec.swing_frame: apex}
    solve_posture(
        exo,
        PostureTarget(apex_soles, com_m, nominal, WALK_JOINT_WEIGHTS),
        f"{what}, step height {height_m:g} m at mid-swing",
    )


def _shifted(q_standing: NDArray, soles: dict[str, pin.SE3], initial_x_m: float) -> NDArray:
    """Standing posture with the base moved forward as far as the mean sole has, in m."""
    q = q_standing.copy()
    q[0] += np.mean([p.translation[0] for p in soles.values()]) - initial_x_m
    return q


BUILDERS = {"sit": build_sit_problem, "stand": build_stand_problem, "walk": build_walk_problem}


def build_problem(exo: ExoModel, params: Params) -> Problem:
    """Problem of the motion ``params.kind`` (dispatch on the parameter type)."""
    if isinstance(params, SitParams):
        return build_sit_problem(exo, params)
    if isinstance(params, StandParams):
        return build_stand_problem(exo, params)
    if isinstance(params, WalkParams):
        return build_walk_problem(exo, params)
    raise TypeError(f"not a motion parameter set: {params!r}")
