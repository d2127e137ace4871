"""Forward simulation of a planned trajectory: feed-forward torques plus joint PD tracking.

Over interval k the drives get the planned torques tau_k as feed-forward and track
q_ref(t) = q_k + (t - t_k) (q_{k+1} - q_k) / dt (joint part; the semi-implicit Euler step
of both backends moves q at v_{k+1} over the interval) with v_ref = v_{k+1}. The base is
not actuated: only the soles' simulated contacts with the floor hold the robot up. After the
last node the final reference is held for HOLD_S with the last torques. A body-weight
support (``body_weight_support``) is the harness's vertical world force at its point on the
pelvis (:mod:`solver.model.harness`), applied every step. MuJoCo does the
physics (:mod:`solver.replay.scene`); Pinocchio gives the planned CoM and sole placements.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.model.harness import Harness
from solver.replay.errors import ModelMismatch
from solver.replay.gains import PdGains, default_gains
from solver.replay.result import (
    FALL_COM_ERROR_M,
    FALL_TILT_RAD,
    LANDING_WINDOW_S,
    LIFTED_HEIGHT_M,
    UNPLANNED_LOAD_N,
    ReplayResult,
)
from solver.replay.scene import Scene, build_scene, to_mujoco_qpos
from solver.trajectory.trajectory import Trajectory

HOLD_S = 1.0


def drive_command(
    gains: PdGains, q_ref: NDArray, v_ref: NDArray, tau_ff: NDArray
) -> NDArray[np.float64]:
    """Actuator ctrl such that kp ctrl - kp q - kd v = tau_ff + kp (q_ref - q) + kd (v_ref - v)."""
    return q_ref + (gains.kd * v_ref + tau_ff) / gains.kp


def sole_normal_forces_N(scene: Scene, data: mujoco.MjData) -> NDArray[np.float64]:
    """Normal force [N] the floor applies to each sole (``SOLE_FRAMES`` order)."""
    forces = np.zeros(len(scene.foot_bodies))
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        bodies = {int(scene.model.geom_bodyid[g]) for g in contact.geom}
        for index, body in enumerate(scene.foot_bodies):
            if body in bodies:
                mujoco.mj_contactForce(scene.model, data, i, wrench)
                forces[index] += wrench[0]
    return forces


def judged_intervals(in_contact: NDArray[np.bool_], time_step_s: float) -> NDArray[np.bool_]:
    """Which (interval, sole) contact states the replay holds against the plan.

    Not judged: the last interval of a contact that lifts off (a tracked foot lifts a few ms
    late), and the last LANDING_WINDOW_S of a swing longer than twice that (its last
    millimetres, the C2 lift profile's slow approach, are touched a few ms early). A contact
    state that differs from its neighbours' for a single interval is always judged.
    """
    judged = np.ones_like(in_contact, dtype=bool)
    window = max(1, round(LANDING_WINDOW_S / time_step_s))
    knots = in_contact.shape[0]
    for sole in range(in_contact.shape[1]):
        flags = in_contact[:, sole]
        start = 0
        while start < knots:
            end = start
            while end + 1 < knots and flags[end + 1] == flags[start]:
                end += 1
            length = end - start + 1
            if end + 1 < knots and flags[start] and length > 1:
                judged[end, sole] = False
            if end + 1 < knots and not flags[start] and length > 2 * window:
                judged[end - window + 1 : end + 1, sole] = False
            start = end + 1
    return judged


def _tilt_rad(qpos: NDArray, q_plan: NDArray) -> float:
    """Angle [rad] between the simulated and the planned pelvis orientation."""
    simulated = pin.Quaternion(qpos[3], qpos[4], qpos[5], qpos[6])
    planned = pin.Quaternion(q_plan[6], q_plan[3], q_plan[4], q_plan[5])
    return float(simulated.angularDistance(planned))


class _Run:
    """One simulation in progress and the figures it accumulates."""

    def __init__(self, exo: ExoModel, traj: Trajectory, scene: Scene, gains: PdGains):
        self.exo, self.traj, self.scene, self.gains = exo, traj, scene, gains
        self.data = mujoco.MjData(scene.model)
        self.data.qpos[:] = to_mujoco_qpos(scene, exo, traj.q[0])
        mujoco.mj_forward(scene.model, self.data)
        self.planned_com = np.array([exo.com_m(q) for q in traj.q])
        self.judged = judged_intervals(traj.in_contact, traj.time_step_s)
        self.com_error = 0.0
        self.peak_effort = 0.0
        self.mismatches = 0
        self.slip = 0.0
        self.anchors: dict[int, NDArray] = {}
        self.fell_at: float | None = None
        self.harness = Harness.of(exo, float(traj.params.get("body_weight_support", 0.0)))
        self.harness_bodies = [(scene.model.body(a.link).id, a) for a in self.harness.attachments]

    def _apply_harness(self) -> None:
        """Each harness force (world z) at its point, as MuJoCo's applied wrench about the
        body's CoM: force (0, 0, F) [N], torque arm x force = (arm_y F, -arm_x F, 0) [Nm]
        (written out: ``np.cross`` of two 3-vectors costs about 24 us, twice a step, and the
        supported walk's replay took 1.16-1.35 s of CPU with it, 0.43-0.45 s without)."""
        data = self.data
        for body, attachment in self.harness_bodies:
            point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ attachment.point_m
            arm = point - data.xipos[body]
            force_n = attachment.force_n
            data.xfrc_applied[body] = (0.0, 0.0, force_n, arm[1] * force_n, -arm[0] * force_n, 0.0)

    def advance(self, q_from: NDArray, q_to: NDArray, v_ref: NDArray, tau: NDArray, steps: int):
        """Integrate ``steps`` time steps tracking the joint segment q_from -> q_to."""
        model, data = self.scene.model, self.data
        for step in range(1, steps + 1):
            q_ref = q_from + (step / steps) * (q_to - q_from)
            data.ctrl[:] = drive_command(self.gains, q_ref, v_ref, tau)
            self._apply_harness()
            mujoco.mj_step(model, data)
        share = np.abs(data.actuator_force) / self.gains.effort
        self.peak_effort = max(self.peak_effort, float(share.max()))

    def observe(self, node: int, interval: int | None) -> bool:
        """Compare the state with node ``node`` of the plan; False once the robot fell."""
        data = self.data
        com_error = float(np.linalg.norm(data.subtree_com[1] - self.planned_com[node]))
        self.com_error = max(self.com_error, com_error)
        if interval is not None:
            self._contacts(interval)
        if com_error > FALL_COM_ERROR_M or _tilt_rad(data.qpos, self.traj.q[node]) > FALL_TILT_RAD:
            self.fell_at = float(data.time)
            return False
        return True

    def _contacts(self, k: int) -> None:
        forces = sole_normal_forces_N(self.scene, self.data)
        flags = self.traj.in_contact
        for index, site in enumerate(self.scene.sole_sites):
            position = self.data.site_xpos[site]
            if flags[k, index]:
                anchor = self.anchors.setdefault(index, position[:2].copy())
                self.slip = max(self.slip, float(np.linalg.norm(position[:2] - anchor)))
                mismatch = position[2] > LIFTED_HEIGHT_M
            else:
                self.anchors.pop(index, None)
                mismatch = forces[index] > UNPLANNED_LOAD_N
            self.mismatches += int(mismatch and self.judged[k, index])

    def final_sole_error_m(self) -> float:
        planned = [
            self.exo.frame_placement(self.traj.q[-1], name).translation
            for name in self.traj.sole_frames
        ]
        return max(
            float(np.linalg.norm(self.data.site_xpos[site] - target))
            for site, target in zip(self.scene.sole_sites, planned, strict=True)
        )


def replay(
    exo: ExoModel, traj: Trajectory, gain_scale: float = 1.0, gains: PdGains | None = None
) -> ReplayResult:
    """Forward-simulate ``traj`` on ``exo`` (the model it was planned for) and measure it.

    gain_scale: factor on the default PD gains (:func:`solver.replay.gains.default_gains`);
    gains: explicit gains instead. Raises ModelMismatch for another model.
    """
    if exo.identity != traj.model_identity:
        raise ModelMismatch(traj.model_identity, exo.identity)
    gains = gains or default_gains(exo, traj.q[0], gain_scale)
    scene = build_scene(exo, gains, float(traj.params.get("friction_coefficient", 0.7)))
    steps = max(1, round(traj.time_step_s / scene.model.opt.timestep))
    run = _Run(exo, traj, scene, gains)
    standing = True
    for k in range(traj.knots):
        run.advance(traj.q[k, 7:], traj.q[k + 1, 7:], traj.v[k + 1, 6:], traj.tau[k], steps)
        standing = run.observe(k + 1, k)
        if not standing:
            break
    if standing:
        hold = round(HOLD_S / scene.model.opt.timestep)
        final = traj.q[-1, 7:]
        run.advance(final, final, np.zeros_like(final), traj.tau[-1], hold)
        run.observe(traj.knots, None)
    return ReplayResult(
        fell=run.fell_at is not None,
        fell_at_s=run.fell_at,
        com_error_max_m=run.com_error,
        slip_max_m=run.slip,
        final_sole_error_max_m=run.final_sole_error_m(),
        contact_mismatches=run.mismatches,
        peak_effort_share=run.peak_effort,
        gain_scale=float(gain_scale),
        simulated_s=float(run.data.time),
    )
