"""Balance checks: CoP margin, friction share, normal-force bounds, load split, sole height.

Recomputed from the trajectory arrays with Pinocchio; the limits come from the motion's own
parameters (``cop_margin_m``, ``friction_share``, ``min_normal_force_n``,
``load_transfer_s``; docs/ocp.md, "Margins"), re-parsed so that defaults fill what an older
file lacks. Every loaded contact interval counts (a sole with at least 1 N, the unloaded
threshold both backends use).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.model.harness import GRAVITY_M_S2
from solver.ocp.force_distribution import reference_wrenches
from solver.ocp.load_transfer import MIN_CONTACT_FORCE_N, normal_force_bounds
from solver.ocp.params import parse_params
from solver.trajectory.trajectory import Trajectory

# solver.ocp imports this package (its solve() validates), so the few solver.ocp functions
# the checks share with the planner are imported when a check runs, not at import time.

# The soles of a Baumgarte-held fddp contact may sink this far (numerical drift; the casadi
# backend holds them exactly); a sole corner lower than that is below the floor.
SOLE_PENETRATION_TOLERANCE_M = 3e-4
# Hard bounds met by IPOPT to its tolerance (1e-6, in m or N) must not fail on rounding.
BOUND_TOLERANCE = 1e-6
# Double support: each sole's normal force within this share of the weight of the static
# (lever-rule) split the CoM position determines (solver.ocp.force_distribution); the rest
# is the CoM acceleration's share, which a static walk keeps small.
LOAD_SPLIT_TOLERANCE = 0.2
Check = dict[str, Any]


def motion_params(traj: Trajectory) -> Any:
    """The trajectory's motion parameters (a ``solver.ocp.params`` set), defaults filling
    keys an older file lacks."""

    return parse_params(traj.kind, traj.params)


def _check(value: float, limit: float, at_least: bool = False) -> Check:
    value = float(value)
    passed = value >= limit if at_least else value <= limit
    return {"value": value, "limit": float(limit), "passed": bool(passed)}


def local_wrenches(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """Contact wrenches (N, n_soles, 6) in each sole's LOCAL axes [N, Nm]."""
    model, data = exo.model, exo.model.createData()
    result = np.zeros_like(traj.contact_wrench)
    for k in range(traj.knots):
        pin.framesForwardKinematics(model, data, traj.q[k + 1])
        for i, name in enumerate(traj.sole_frames):
            rotation = data.oMf[exo.frame_id(name)].rotation
            wrench = traj.contact_wrench[k, i]
            result[k, i] = np.concatenate([rotation.T @ wrench[:3], rotation.T @ wrench[3:]])
    return result


def cop_m(wrench: NDArray) -> NDArray[np.float64]:
    """Centre of pressure (x, y) [m] in the sole frame of a LOCAL sole wrench."""
    return np.array([-wrench[4], wrench[3]]) / wrench[2]


def contact_sets(traj: Trajectory) -> list[tuple[str, ...]]:
    """The soles in contact over each interval."""
    return [
        tuple(name for i, name in enumerate(traj.sole_frames) if traj.in_contact[k, i])
        for k in range(traj.knots)
    ]


def sole_weight_n(exo: ExoModel, traj: Trajectory) -> float:
    """Weight [N] the soles carry: what the harness (``body_weight_support``) leaves."""
    support = float(motion_params(traj).body_weight_support)
    return (1.0 - support) * exo.total_mass_kg() * GRAVITY_M_S2


def _force_checks(exo: ExoModel, traj: Trajectory, params: Any, local: NDArray) -> dict[str, Check]:
    weight = sole_weight_n(exo, traj)
    bounds = normal_force_bounds(contact_sets(traj), traj.time_step_s, params, weight)
    lower_margin, ramp_margin = np.inf, np.inf
    for k, per_sole in enumerate(bounds):
        for name, (lower, upper) in per_sole.items():
            fz = local[k, traj.sole_frames.index(name), 2]
            lower_margin = min(lower_margin, fz - lower)
            if np.isfinite(upper):
                ramp_margin = min(ramp_margin, upper - fz)
    checks = {"min_normal_force_margin_N": _check(lower_margin, -BOUND_TOLERANCE, True)}
    if np.isfinite(ramp_margin):
        checks["load_transfer_margin_N"] = _check(ramp_margin, -BOUND_TOLERANCE, True)
    return checks


def load_split_errors(exo: ExoModel, traj: Trajectory, local: NDArray) -> NDArray[np.float64]:
    """Per double-support interval, max |fz_i - fz_ref_i| / W over the soles, where fz_ref is
    the static split of the planned CoM (``solver.ocp.force_distribution``) and W the weight
    the soles carry (:func:`sole_weight_n`)."""
    weight = sole_weight_n(exo, traj)
    errors = []
    model, data = exo.model, exo.model.createData()
    for k, contacts in enumerate(contact_sets(traj)):
        if len(contacts) < 2:
            continue
        pin.framesForwardKinematics(model, data, traj.q[k + 1])
        soles = {name: data.oMf[exo.frame_id(name)] for name in contacts}
        reference = reference_wrenches(soles, contacts, exo.com_m(traj.q[k + 1]), weight)
        errors.append(
            max(
                abs(local[k, traj.sole_frames.index(name), 2] - reference[name][2]) / weight
                for name in contacts
            )
        )
    return np.array(errors)


def lowest_sole_corner_m(exo: ExoModel, traj: Trajectory) -> float:
    """Lowest height [m] of any sole-plate corner over all nodes (< 0: below the floor)."""
    dims = exo.description.dimensions
    hx, hy = dims.sole_length_m / 2, dims.sole_width_m / 2
    corners = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    model, data = exo.model, exo.model.createData()
    lowest = np.inf
    for q in traj.q:
        pin.framesForwardKinematics(model, data, q)
        for name in traj.sole_frames:
            placement = data.oMf[exo.frame_id(name)]
            heights = corners @ placement.rotation[2] + placement.translation[2]
            lowest = min(lowest, float(heights.min()))
    return lowest


def balance_checks(exo: ExoModel, traj: Trajectory) -> dict[str, Check]:
    """CoP margin, friction share, normal-force bounds, load split and sole height checks."""

    params = motion_params(traj)
    dims = exo.description.dimensions
    half = np.array([dims.sole_length_m / 2, dims.sole_width_m / 2])
    local = local_wrenches(exo, traj)
    loaded = traj.in_contact & (local[:, :, 2] >= MIN_CONTACT_FORCE_N)
    margins = [float((half - np.abs(cop_m(w))).min()) for w in local[loaded]]
    ratios = [np.hypot(w[0], w[1]) / w[2] for w in local[loaded]]
    mu = float(params.friction_coefficient)
    split = load_split_errors(exo, traj, local)
    checks = {
        # no loaded interval to check is a failure, not a pass: NaN fails (null in JSON)
        "min_cop_margin_m": _check(
            min(margins, default=np.nan), params.cop_margin_m - BOUND_TOLERANCE, True
        ),
        "max_friction_ratio": _check(
            max(ratios, default=np.nan), params.friction_share * mu + BOUND_TOLERANCE
        ),
        **_force_checks(exo, traj, params, local),
        "min_sole_height_m": _check(
            lowest_sole_corner_m(exo, traj), -SOLE_PENETRATION_TOLERANCE_M, at_least=True
        ),
    }
    if split.size:
        checks["max_load_split_error"] = _check(split.max(), LOAD_SPLIT_TOLERANCE)
    return checks
