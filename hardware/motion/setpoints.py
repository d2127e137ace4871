"""The set-point table: a trajectory resampled to the cycle rate, in actuator space.

Between two shooting nodes k and k+1 (interval dt) each independent joint follows the cubic
Hermite curve through the nodes' positions q_k, q_k+1 and velocities v_k, v_k+1: positions
and velocities are exact at every node and continuous between them, and the mean
acceleration over the interval is (v_k+1 - v_k) / dt = a_k, the OCP's own (its integrator
holds a_k over the interval). Actuator positions and velocities come from the hybrid model
at every sample (q = gamma(y), act = q_a, act_d = G_a yd; paper eqs. 1-2); the feed-forward
forces u = P tau (actuation-space inverse dynamics with the trajectory's contact wrenches and,
for a motion planned with body-weight support, the harness's) are held over each interval,
as the OCP holds its torques and contact forces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.hybrid import (
    SHARED_MODEL_LOCK,
    HybridModelError,
    actuation_inverse_dynamics,
    shared_hybrid_model,
)
from solver.model import ExoModel
from solver.model.harness import Harness
from solver.ocp.validation.actuator_checks import external_wrenches
from solver.trajectory import Trajectory

MAX_RATE_HZ = 4000.0


class SetpointError(ValueError):
    """A trajectory cannot be turned into a set-point table (bad rate or unresolvable pose)."""


@dataclass(frozen=True)
class SetpointTable:
    """What the loop streams, one row per cycle.

    time_s (S) [s] from the motion's start; joint_position / joint_velocity (S, 20) the
    independent joints (tree-abstraction order, m or rad and rates); position, velocity,
    force (S, 20) the actuators in Table I order ([m] or [rad], [m/s] or [rad/s], feed-forward
    [N] or [Nm]); interval (S) the shooting interval each row lies in; phases the phase
    label of each interval; in_contact (N, soles) which sole of ``sole_frames`` is on the
    floor in each interval; node_position (N+1, 20) the actuator positions at the nodes.
    """

    rate_hz: float
    time_s: NDArray[np.float64]
    joint_position: NDArray[np.float64]
    joint_velocity: NDArray[np.float64]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    force: NDArray[np.float64]
    interval: NDArray[np.int64]
    phases: tuple[str, ...]
    in_contact: NDArray[np.bool_]
    sole_frames: tuple[str, ...]
    node_position: NDArray[np.float64]
    node_time_s: NDArray[np.float64]
    actuator_names: tuple[str, ...]

    @property
    def samples(self) -> int:
        """Number of cycles S."""
        return int(self.time_s.shape[0])

    def soles_in_contact(self, row: int) -> tuple[str, ...]:
        """The soles on the floor at ``row`` (in the interval that row lies in)."""
        flags = self.in_contact[self.interval[row]]
        return tuple(frame for frame, on in zip(self.sole_frames, flags, strict=True) if on)

    @property
    def duration_s(self) -> float:
        """Time of the last row [s]."""
        return float(self.time_s[-1])


def hermite(
    t_s: NDArray[np.float64], traj: Trajectory
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Independent-joint positions and velocities at times ``t_s`` [s], and their interval.

    Cubic Hermite per interval through (q_k, v_k) and (q_k+1, v_k+1), s = (t - t_k) / dt.
    """
    dt = traj.time_step_s
    k = np.clip(np.floor((t_s - traj.time_s[0]) / dt).astype(np.int64), 0, traj.knots - 1)
    s = ((t_s - traj.time_s[k]) / dt)[:, None]
    q0, q1 = traj.q[k, 7:], traj.q[k + 1, 7:]
    v0, v1 = traj.v[k, 6:] * dt, traj.v[k + 1, 6:] * dt
    s2, s3 = s**2, s**3
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, 6 * s - 6 * s2, 3 * s2 - 2 * s
    position = h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1
    velocity = (d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1) / dt
    return position, velocity, k


def interval_forces(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """Actuator forces (N, 20) [N, Nm] of each interval from actuation inverse dynamics, with
    the trajectory's sole wrenches and, for a motion planned with body-weight support, the
    harness's (the same external wrenches the validation checked against Table I)."""
    hybrid = shared_hybrid_model(exo)
    harness = Harness.of(exo, float(traj.params.get("body_weight_support", 0.0)))
    forces = np.zeros((traj.knots, 20))
    for k in range(traj.knots):
        forces[k] = actuation_inverse_dynamics(
            hybrid,
            traj.q[k, :7],
            traj.v[k, :6],
            traj.a[k, :6],
            traj.q[k, 7:],
            traj.v[k, 6:],
            traj.a[k, 6:],
            external_wrenches(exo, traj, k, harness),
        )
    return forces


def build_setpoints(exo: ExoModel, traj: Trajectory, rate_hz: float) -> SetpointTable:
    """Resample ``traj`` to ``rate_hz`` [Hz] and map it to the actuators (module docstring).

    Rows at t = j / rate_hz for j = 0 .. floor(T rate_hz), plus the final node when T is not
    a whole number of cycles. Raises SetpointError for a bad rate, or naming the row whose
    pose the hybrid model refuses (out of Table I / II, unassemblable).
    """
    if not np.isfinite(rate_hz) or not 0 < rate_hz <= MAX_RATE_HZ:
        raise SetpointError(f"rate_hz must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
    duration = float(traj.time_s[-1] - traj.time_s[0])
    count = int(np.floor(duration * rate_hz + 1e-9)) + 1
    t = traj.time_s[0] + np.arange(count) / rate_hz
    if duration - (t[-1] - traj.time_s[0]) > 1e-9:
        t = np.append(t, traj.time_s[-1])
    y, yd, interval = hermite(t, traj)
    position, velocity = np.zeros_like(y), np.zeros_like(y)
    with SHARED_MODEL_LOCK:  # the supervisor's API threads share the model
        hybrid = shared_hybrid_model(exo)
        for j in range(len(t)):
            try:
                velocity[j] = hybrid.actuator_velocities(y[j], yd[j])
                position[j] = hybrid.actuator_positions(y[j])
            except HybridModelError as error:
                raise SetpointError(f"row {j} (t = {t[j] - t[0]:.4f} s): {error}") from error
        nodes = np.array([hybrid.actuator_positions(traj.q[k, 7:]) for k in range(traj.knots + 1)])
        forces = interval_forces(exo, traj)
    return SetpointTable(
        rate_hz=float(rate_hz),
        time_s=t - t[0],
        joint_position=y,
        joint_velocity=yd,
        position=position,
        velocity=velocity,
        force=forces[interval],
        interval=interval,
        phases=traj.phases,
        in_contact=np.asarray(traj.in_contact, dtype=bool),
        sole_frames=tuple(traj.sole_frames),
        node_position=nodes,
        node_time_s=traj.time_s - traj.time_s[0],
        actuator_names=hybrid.actuator_names,
    )
