"""Joint-level PD gains of the simulated joint controllers.

Each of the 20 joints is driven like a position-controlled drive with feed-forward:
``tau = clip(tau_ff + Kp (q_ref - q) + Kd (v_ref - v), -tau_max, tau_max)``.

Kp_i = tau_max,i / e_full: the controller commands the joint's full effort (Table I via
``model.effortLimit``) at a position error of ``e_full`` = 0.02 rad (revolute) or 0.002 m
(prismatic: spine translations and the knee stroke, whose lever makes 2 mm of stroke a few
hundredths of a radian of knee angle). That is 8800 Nm/rad at the hip, 1400 Nm/rad at the
ankle and 331 kN/m at the knee actuator: stiff but within what the real drives reach at 1 kHz
with their gearboxes (a real drive's position loop is limited by its gearbox compliance and
bandwidth, not by its current loop). Kd_i = 2 zeta sqrt(Kp_i M_ii(q_0)) with zeta = 1:
critically damped for the joint-space inertia M_ii of the start posture (Pinocchio CRBA).
``scale`` multiplies both Kp and Kd (the judged robustness runs use 0.5 and 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.replay.errors import InvalidGainScale

FULL_EFFORT_ERROR_RAD = 0.02
FULL_EFFORT_ERROR_M = 0.002
DAMPING_RATIO = 1.0


@dataclass(frozen=True)
class PdGains:
    """Per-joint gains in the model's joint order: kp [Nm/rad or N/m], kd [Nm s/rad or
    N s/m], effort limit [Nm or N]."""

    kp: NDArray[np.float64]
    kd: NDArray[np.float64]
    effort: NDArray[np.float64]


def is_prismatic(exo: ExoModel, joint: str) -> bool:
    """Whether an independent joint is prismatic (its position is in m)."""
    return exo.model.joints[exo.model.getJointId(joint)].shortname().startswith("JointModelP")


def default_gains(exo: ExoModel, q0: NDArray[np.float64], scale: float = 1.0) -> PdGains:
    """The documented gains (module docstring) at start posture ``q0``, times ``scale``."""
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0.0):
        raise InvalidGainScale(scale)
    v_index = np.array([exo.joint_v_index(name) for name in exo.joint_names])
    effort = exo.model.effortLimit[v_index].copy()
    full_error = np.array(
        [
            FULL_EFFORT_ERROR_M if is_prismatic(exo, name) else FULL_EFFORT_ERROR_RAD
            for name in exo.joint_names
        ]
    )
    stiffness = effort / full_error
    inertia = np.diag(pin.crba(exo.model, exo.model.createData(), q0))[v_index]
    damping = 2.0 * DAMPING_RATIO * np.sqrt(stiffness * inertia)
    return PdGains(scale * stiffness, scale * damping, effort)
