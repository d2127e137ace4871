"""The one stage factory: cost terms and constraints of every interval and node, as data.

Interval k (0..N-1) carries the running terms of its phase (eq. (6): CoM target of the phase
end, torque and posture regularisation, swing-foot tracking) plus the phase-end terms of node
k; the terminal node N carries the phase-end terms of the last phase and the posture term,
without torque. Phase-end terms are weighted once (divided by dt when they sit in a running
interval, whose cost is multiplied by dt), as Crocoddyl sums costs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model.harness import GRAVITY_M_S2
from solver.ocp.costs import Term
from solver.ocp.force_distribution import reference_wrenches
from solver.ocp.load_transfer import normal_force_bounds
from solver.ocp.problem import Phase, Problem
from solver.ocp.profiles import smooth_step
from solver.ocp.smoothness import acceleration_weights


@dataclass(frozen=True)
class Stage:
    """Interval k: its phase, contacts, cost terms, the CoM box of a swing phase and the
    normal-force bounds of its contacts.

    com_box_m: ((x_min, y_min), (x_max, y_max)) the CoM ground projection must stay in
    (the stance sole shrunk by the margin), or None; normal_force_n: per contact sole the
    (lower, upper) bound of its normal force in [N] (:mod:`solver.ocp.load_transfer`);
    wrench_reference: per contact sole the static reference wrench at its centre,
    world-aligned [N, Nm] (:mod:`solver.ocp.force_distribution`); acceleration_weight: weight
    of the smoothness cost 0.5 |a_k|^2 [1/(m/s^2 or rad/s^2)^2] (:mod:`solver.ocp.smoothness`).
    """

    phase: Phase
    contacts: tuple[str, ...]
    terms: tuple[Term, ...]
    com_box_m: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    normal_force_n: dict[str, tuple[float, float]]
    wrench_reference: dict[str, NDArray[np.float64]]
    acceleration_weight: float


def _state_scale(problem: Problem) -> NDArray[np.float64]:
    w = problem.weights
    nv = problem.exo.model.nv
    return np.concatenate([w.posture * w.posture_scale(nv), np.full(nv, w.velocity)])


def _state_target(problem: Problem, phase: Phase) -> NDArray[np.float64]:
    return np.concatenate([phase.posture_target, np.zeros(problem.exo.model.nv)])


def _phase_end_terms(problem: Problem, phase: Phase, factor: float) -> list[Term]:
    """Terms on the node ending ``phase``: CoM target, rest (v = 0), swing-foot landing."""
    w = problem.weights
    nv = problem.exo.model.nv
    rest = np.concatenate([np.zeros(nv), np.full(nv, w.rest)])
    terms = [
        Term(f"{phase.spec.label}_com_end", "com", w.com_phase_end * factor, phase.com_target_m),
        Term(
            f"{phase.spec.label}_rest", "state", factor, _state_target(problem, phase), scale=rest
        ),
    ]
    frame = phase.spec.swing_frame
    if frame is not None:
        terms.append(
            Term(
                f"{phase.spec.label}_landing",
                "foot_placement",
                w.foot_phase_end * factor,
                phase.soles[frame],
                frame,
            )
        )
        terms.append(
            Term(
                f"{phase.spec.label}_landing_velocity",
                "foot_velocity",
                w.foot_phase_end * factor,
                np.zeros(6),
                frame,
            )
        )
    return terms


def _running_terms(
    problem: Problem, phase: Phase, previous: Phase | None, index_in_phase: int
) -> list[Term]:
    """Running terms at node ``index_in_phase`` of a phase.

    The CoM and posture references move from the previous phase's end targets to this
    phase's along a smooth step and reach c_ref(t_N), q_ref(t_N) at the phase end (where the
    phase-end terms weigh them fully). Tracking this path rather than the bare end target
    (paper eq. (6)) keeps the DDP well conditioned, as in Crocoddyl's biped gaits.
    """
    w = problem.weights
    model = problem.exo.model
    blend = smooth_step(index_in_phase / phase.spec.knots)
    com_start = _com_start(problem, previous)
    q_start = problem.x0[: model.nq] if previous is None else previous.posture_target
    com = com_start + blend * (phase.com_target_m - com_start)
    q_ref = pin.interpolate(model, q_start, phase.posture_target, blend)
    terms = [
        Term("com", "com", w.com, com),
        Term("torque", "torque", w.torque),
        Term(
            "posture",
            "state",
            1.0,
            np.concatenate([q_ref, np.zeros(model.nv)]),
            scale=_state_scale(problem),
        ),
    ]
    if phase.swing_reference_m is not None and index_in_phase > 0:
        # The reference at the end of interval j-1 is the target of node j, the start of j.
        terms.append(
            Term(
                "swing_foot",
                "foot_translation",
                w.foot,
                phase.swing_reference_m[index_in_phase - 1],
                phase.spec.swing_frame,
            )
        )
    return terms


def _com_start(problem: Problem, previous: Phase | None) -> NDArray[np.float64]:
    if previous is None:
        return problem.exo.com_m(problem.x0[: problem.exo.model.nq])
    return previous.com_target_m


def _com_box(problem: Problem, phase: Phase) -> tuple[NDArray, NDArray] | None:
    if phase.spec.swing_frame is None or phase.spec.stance_frame is None:
        return None
    dims = problem.exo.description.dimensions
    margin = float(problem.params.com_margin_m)  # type: ignore[union-attr]
    half = np.array([dims.sole_length_m / 2 - margin, dims.sole_width_m / 2 - margin])
    centre = phase.soles[phase.spec.stance_frame].translation[:2]
    return centre - half, centre + half


def stages(problem: Problem) -> tuple[Stage, ...]:
    """The N interval stages of a problem."""
    dt = problem.time_step_s
    contacts = [phase.spec.contacts for phase in problem.phase_of_knot()]
    # The soles carry what the harness does not (solver.model.harness: the harness point is
    # above the standing CoM, so the static split keeps the CoM as its load centre).
    support = float(problem.params.body_weight_support)
    weight_n = (1.0 - support) * problem.exo.total_mass_kg() * GRAVITY_M_S2
    bounds = normal_force_bounds(contacts, dt, problem.params, weight_n)
    smoothness = acceleration_weights(contacts, dt, problem.weights)
    result: list[Stage] = []
    previous: Phase | None = None
    for phase in problem.phases:
        for j in range(phase.spec.knots):
            terms = _running_terms(problem, phase, previous, j)
            if j == 0 and previous is not None:
                terms += _phase_end_terms(problem, previous, 1.0 / dt)
            com_ref = next(term.target for term in terms if term.name == "com")
            stage = Stage(
                phase,
                phase.spec.contacts,
                tuple(terms),
                _com_box(problem, phase),
                bounds[len(result)],
                reference_wrenches(phase.soles, phase.spec.contacts, com_ref, weight_n),
                smoothness[len(result)],
            )
            result.append(stage)
        previous = phase
    return tuple(result)


def terminal_terms(problem: Problem) -> tuple[Term, ...]:
    """Terms of node N: the last phase's end targets and posture, no torque term."""
    last = problem.phases[-1]
    posture = Term(
        "posture", "state", 1.0, _state_target(problem, last), scale=_state_scale(problem)
    )
    return (*_phase_end_terms(problem, last, 1.0), posture)


def sole_placements(stage: Stage) -> dict[str, pin.SE3]:
    """Where each contact sole of a stage is held (its placement at the phase end)."""
    return {name: stage.phase.soles[name] for name in stage.contacts}
