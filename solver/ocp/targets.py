"""Phase-end reference postures by bounded inverse kinematics, and the reachability check.

The paper's posture cost pulls q towards q_ref(t_N), the posture at the end of each phase.
We compute q_ref as the configuration closest to a nominal posture that puts the soles in
contact at their placements and the CoM at its target, with every joint inside its Table II
range. If no such configuration exists the motion is infeasible, and the joints pressed
against their ranges name the violated limit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import OptimizeResult, least_squares

from solver.errors import Infeasible
from solver.memo import Memo
from solver.model import ExoModel, joint_range
from solver.ocp.actuator_reach import check_actuator_reach

CONTACT_WEIGHT = 1e3  # per m (translation) and rad (rotation) of sole placement error
COM_WEIGHT = 1e3  # per m of CoM error
POSTURE_WEIGHT = 1e-1  # per m or rad of deviation from the nominal posture
RANGE_MARGIN = 0.02  # fraction of each joint range kept free for the dynamics
CONTACT_TOLERANCE_M = 1e-4
COM_TOLERANCE_M = 2e-3


@dataclass(frozen=True)
class PostureTarget:
    """What a reference posture must achieve.

    soles: world placement of each sole frame that must be met; com_m: world CoM in [m];
    nominal: configuration (nq) the posture stays close to; joint_weights: relative posture
    weight per independent joint (default 1), e.g. low on the knees so they move first.
    """

    soles: Mapping[str, pin.SE3]
    com_m: NDArray[np.float64]
    nominal: NDArray[np.float64]
    joint_weights: Mapping[str, float] | None = None


def _bounds(exo: ExoModel, seed: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Tangent-space bounds around ``seed`` keeping joints inside the shrunk Table II ranges."""
    lower = np.full(exo.model.nv, -np.inf)
    upper = np.full(exo.model.nv, np.inf)
    for name in exo.joint_names:
        rng = joint_range(name)
        margin = RANGE_MARGIN * (rng.upper - rng.lower)
        iq, iv = exo.joint_q_index(name), exo.joint_v_index(name)
        lower[iv] = rng.lower + margin - seed[iq]
        upper[iv] = rng.upper - margin - seed[iq]
    return lower, upper


def _weights(exo: ExoModel, target: PostureTarget) -> NDArray[np.float64]:
    weights = np.ones(exo.model.nv)
    weights[:6] = 0.0  # the base goes where the soles and the CoM put it
    for name, value in (target.joint_weights or {}).items():
        weights[exo.joint_v_index(name)] = value
    return np.sqrt(POSTURE_WEIGHT * weights)


class PostureResidual:
    """The IK's weighted residual r(dq) and its Jacobian dr/d(dq) [per unit of dq], with
    q = seed (+) dq on the configuration manifold: the sole placement errors log6(P^-1 oMf)
    (per sole, 6), the CoM error (3) and the deviation from the nominal posture (nv).

    The Jacobian is Pinocchio's (frame Jacobians through Jlog6, the CoM Jacobian, the
    derivatives of difference and integrate): one evaluation instead of the nv + 1 residuals
    a finite-difference Jacobian takes (tests/ocp/test_problem.py checks it against central
    differences)."""

    def __init__(self, exo: ExoModel, target: PostureTarget):
        self.model, self.data = exo.model, exo.model.createData()
        self.target = target
        self.seed = target.nominal.copy()
        self.sole_ids = {name: exo.frame_id(name) for name in target.soles}
        self.posture_weights = _weights(exo, target)

    def configuration(self, dq: NDArray) -> NDArray:
        """q = seed (+) dq."""
        return pin.integrate(self.model, self.seed, dq)

    def __call__(self, dq: NDArray) -> NDArray:
        model, data, target = self.model, self.data, self.target
        q = self.configuration(dq)
        pin.framesForwardKinematics(model, data, q)
        parts = [
            CONTACT_WEIGHT * pin.log6(placement.actInv(data.oMf[self.sole_ids[name]])).vector
            for name, placement in target.soles.items()
        ]
        parts.append(COM_WEIGHT * (pin.centerOfMass(model, data, q, False) - target.com_m))
        parts.append(self.posture_weights * pin.difference(model, target.nominal, q))
        return np.concatenate(parts)

    def jacobian(self, dq: NDArray) -> NDArray:
        """dr/d(dq) ((6 soles + 3 + nv) x nv)."""
        model, data, target = self.model, self.data, self.target
        q = self.configuration(dq)
        pin.computeJointJacobians(model, data, q)  # forward kinematics included
        pin.updateFramePlacements(model, data)
        rows = []
        for name, placement in target.soles.items():
            frame = self.sole_ids[name]
            error = placement.actInv(data.oMf[frame])  # oMf (+) J v: log6 moves by Jlog6 J v
            local = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL)
            rows.append(CONTACT_WEIGHT * pin.Jlog6(error) @ local)
        rows.append(COM_WEIGHT * pin.jacobianCenterOfMass(model, data, q, False))
        deviation = pin.dDifference(model, target.nominal, q, pin.ArgumentPosition.ARG1)
        rows.append(self.posture_weights[:, None] * deviation)
        return np.vstack(rows) @ pin.dIntegrate(model, self.seed, dq, pin.ArgumentPosition.ARG1)


def solve_posture(exo: ExoModel, target: PostureTarget, what: str) -> NDArray[np.float64]:
    """Reference posture q (nq) meeting ``target``; raises Infeasible naming the binding limit.

    The limit is a Table II joint range the IK presses against, or the Table I actuator the
    hybrid model finds out of its stroke at the posture.

    ``what`` describes the requested motion for the error message (e.g. "CoM drop 0.30 m").

    The problem does not change when the soles, the CoM and the nominal posture move along
    the floor together (the base is free, the ranges are the joints'), so it is solved with
    the nominal base over the origin and the answer moved back; answers are memoised per
    model and target in that frame (``_POSTURES``): a walk's third and fourth steps repeat
    its first two a stride on, and a job's problem the postures of its parameter check.
    """
    shift = np.array([target.nominal[0], target.nominal[1], 0.0])
    local = _moved(target, -shift)
    q = _POSTURES.get((exo.identity, _target_key(local)), lambda: _solve(exo, local, what))
    q = q.copy()
    q[:2] += shift[:2]
    return q


# (model identity, target key) -> posture at the origin; a walk asks 13 (7 distinct), the
# feasibility analysis and the solve of one job the same ones again
POSTURE_MEMO_SIZE = 256
_POSTURES: Memo[tuple[str, bytes], NDArray[np.float64]] = Memo(POSTURE_MEMO_SIZE)
# A target's key holds its numbers rounded to this many decimals [m, rad]: the same target
# reached by other sums (a sole two steps on against one step twice) meets the same key.
KEY_DECIMALS = 12


def _moved(target: PostureTarget, offset_m: NDArray[np.float64]) -> PostureTarget:
    """``target`` with its soles, CoM and nominal base moved by ``offset_m`` (world, [m])."""
    nominal = target.nominal.copy()
    nominal[:3] += offset_m
    soles = {
        name: pin.SE3(placement.rotation, placement.translation + offset_m)
        for name, placement in target.soles.items()
    }
    return PostureTarget(soles, target.com_m + offset_m, nominal, target.joint_weights)


def _target_key(target: PostureTarget) -> bytes:
    parts = [np.asarray(p.homogeneous) for p in target.soles.values()]
    parts += [target.com_m, target.nominal]
    weights = sorted((target.joint_weights or {}).items())
    names = ",".join([*target.soles, *(name for name, _ in weights)])
    parts.append(np.array([value for _, value in weights], dtype=np.float64))
    numbers = np.round(np.concatenate([np.ravel(p) for p in parts]), KEY_DECIMALS) + 0.0
    return names.encode() + b"|" + numbers.tobytes()


def _solve(exo: ExoModel, target: PostureTarget, what: str) -> NDArray[np.float64]:
    residual = PostureResidual(exo, target)
    lower, upper = _bounds(exo, residual.seed)
    start = np.clip(np.zeros(exo.model.nv), lower, upper)
    result = least_squares(
        residual,
        start,
        jac=residual.jacobian,
        bounds=(lower, upper),
        method="trf",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-10,
        max_nfev=400,
    )
    q = residual.configuration(result.x)
    _check_reached(exo, q, target, result, what)
    check_actuator_reach(exo, q, what)
    return q


def _check_reached(
    exo: ExoModel, q: NDArray, target: PostureTarget, result: OptimizeResult, what: str
) -> None:
    data = exo.model.createData()
    pin.framesForwardKinematics(exo.model, data, q)
    contact_error = max(
        (
            np.linalg.norm(pin.log6(p.actInv(data.oMf[exo.frame_id(n)])).vector)
            for n, p in target.soles.items()
        ),
        default=0.0,
    )
    com_error = float(np.linalg.norm(pin.centerOfMass(exo.model, data, q) - target.com_m))
    if contact_error <= CONTACT_TOLERANCE_M and com_error <= COM_TOLERANCE_M:
        return
    binding = binding_joints(exo, result)
    limit = binding[0] if binding else "kinematic reach of the legs"
    others = f"; also at their range: {', '.join(binding[1:4])}" if len(binding) > 1 else ""
    raise Infeasible(
        limit,
        f"{what}: the closest posture within the Table II ranges misses "
        f"the CoM target by {com_error:.3f} m and the sole placements by "
        f"{contact_error:.3f} m{others}",
    )


def binding_joints(exo: ExoModel, result: OptimizeResult) -> list[str]:
    """Joints held at their (shrunk) Table II range by the IK, most constraining first.

    A joint is binding when it sits on a bound (``active_mask``); the size of the cost
    gradient there (the bound's multiplier) orders them. Formatted ``"name range [a, b] unit
    (Table II)"``.
    """
    ranked = []
    for name in exo.joint_names:
        iv = exo.joint_v_index(name)
        if result.active_mask[iv] != 0:
            rng = joint_range(name)
            joint = exo.model.joints[exo.model.getJointId(name)]
            unit = "m" if "JointModelP" in joint.shortname() else "rad"
            ranked.append(
                (
                    abs(result.grad[iv]),
                    f"{name} range [{rng.lower:g}, {rng.upper:g}] {unit} (Table II)",
                )
            )
    return [text for _, text in sorted(ranked, reverse=True)]
