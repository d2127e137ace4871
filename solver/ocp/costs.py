"""Cost weights of the motions (paper Sec. III-C, eq. (6)) and the paper's cost on any solution.

Running cost  l = a_com |c - c_ref(t_N)|^2 + a_tau |tau|^2 + a_q |q (-) q_ref(t_N)|^2_W
                  + a_v |v|^2_W + a_foot |r - r_ref(t)|^2   (foot term in swing phases only),
terminal cost l_N = the same without the torque term. The weights were tuned on the default
problems (docs/ocp.md); like the paper's they are empirical. Costs are summed as Crocoddyl
does: running terms times the time step, phase-end and terminal terms once.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class CostWeights:
    """Weights alpha_c of eq. (6); the unit of each is 1 / (unit of its residual)^2.

    com: CoM target in running knots [1/m^2]; com_phase_end: CoM target at the last knot of
    each phase and in the terminal cost [1/m^2]; torque: joint torque regularisation
    [1/(N or Nm)^2]; posture: posture regularisation [1/(m or rad)^2] (scaled per joint by
    ``posture_base``/``posture_joint``/``posture_spine``: the spine is held near its reference
    because its Stewart actuators run out of stroke (Table I) long before the spine joints
    reach their Table II ranges); velocity: velocity regularisation
    [1/(m/s or rad/s)^2]; foot: swing-foot translation tracking [1/m^2]; foot_phase_end:
    swing-foot placement (translation and orientation) and zero landing velocity at the end
    of a swing [1/m^2, 1/rad^2, 1/(m/s)^2]; rest: zero velocity at every phase end
    [1/(m/s or rad/s)^2] (a static motion pauses between phases); limits: barrier on joint
    ranges and velocities;
    wrench_cone: barrier keeping contact wrenches in the friction / CoP cone; com_support:
    barrier keeping the CoM over the stance sole in swing phases; contact_force and
    contact_moment: the load-split cost, on the deviation of every contact wrench from the
    static distribution of :mod:`solver.ocp.force_distribution`, its forces [1/N^2] and its
    moments about the sole centre [1/(Nm)^2] (docs/ocp.md, "Margins");
    floor_clearance: barrier keeping a swinging sole above the floor (fddp; casadi holds the
    sole corners above it hard); smoothness: 0.5 |a|^2 on the generalised acceleration
    [1/(m/s^2 or rad/s^2)^2], which removes the knot-to-knot zig-zag of the legs that DDP
    otherwise leaves at lift-off (docs/ocp.md, "Smoothness"); switch_smoothness: the
    extra acceleration weight at a contact switch [1/(m/s^2 or rad/s^2)^2], fading to zero
    over switch_window_s [s] on either side, so the acceleration does not jump where the
    contacts change (:mod:`solver.ocp.smoothness`; 0, off, by default: docs/ocp.md).
    """

    com: float = 1e4
    com_phase_end: float = 1e5
    torque: float = 1e-3
    posture: float = 1e1
    posture_base: float = 10.0
    posture_joint: float = 1.0
    posture_spine: float = 100.0
    velocity: float = 1.0
    foot: float = 1e4
    foot_phase_end: float = 1e6
    rest: float = 1e3
    limits: float = 1e5
    wrench_cone: float = 1e2
    com_support: float = 1e6
    contact_force: float = 1e-2
    contact_moment: float = 1e-1
    floor_clearance: float = 1e6
    smoothness: float = 10.0
    switch_smoothness: float = 0.0
    switch_window_s: float = 0.15

    def posture_scale(self, nv: int) -> NDArray[np.float64]:
        """Per-coordinate posture weights (nv): base 6, then the 20 joints."""
        scale = np.full(nv, self.posture_joint)
        scale[:6] = self.posture_base
        scale[6:12] = self.posture_spine  # spine joints come first (paper order)
        return scale

    def contact_wrench_scale(self) -> NDArray[np.float64]:
        """Weights of the wrench deviation [fx, fy, fz, mx, my, mz] of one contact."""
        f, m = self.contact_force, self.contact_moment
        return np.array([f, f, f, m, m, m])

    def for_load(self, ratio: float) -> CostWeights:
        """These weights for soles that carry ``ratio`` times the bare robot's weight.

        The weights were tuned on the bare robot (ratio 1). The load-split residual (each
        contact wrench against its static split) is a force and a moment, which grow with
        the load like ``ratio``, while the CoM, posture, rest and foot residuals are
        kinematic (m, rad, m/s): unscaled, a 110 kg wearer's load-split term weighed ratio^2
        = 3.8 (walk) to 13 (sit) times more against the rest terms than in the tuning, and
        fddp diverged in the walk and did not converge in the sit (docs/wearer.md).
        Dividing the load-split weights by ratio^2 keeps that trade-off where it was tuned.
        The torque weight is not scaled: it is also the one cost on the controls
        themselves, and scaling it too left the 1.95 m, 110 kg sit at 108 iterations and
        its replay at 19.5 mm of CoM error (48 and 7.9 mm without). Ratio 1 returns these
        weights.
        """
        if ratio <= 0.0:
            raise ValueError(f"load ratio must be positive, got {ratio}")
        if ratio == 1.0:
            return self
        share = 1.0 / ratio**2
        return replace(
            self,
            contact_force=self.contact_force * share,
            contact_moment=self.contact_moment * share,
        )


DEFAULT_WEIGHTS = CostWeights()
# |v_N| of the last node [m/s, rad/s]: the motion ends at rest. The validation's final-speed
# check allows 0.05; the rest terms alone left the walks of a 70 kg wearer at 0.054 (issue
# 14). casadi bounds every speed of the last node by it; fddp puts a barrier there.
FINAL_SPEED_BOUND = 0.04


TermKind = Literal["com", "torque", "state", "foot_translation", "foot_placement", "foot_velocity"]


@dataclass(frozen=True)
class Term:
    """One weighted cost term 0.5 * weight * |r|^2_W of a node or interval, as data.

    kind and residual r: ``com`` c(q) - target [m]; ``torque`` tau [N, Nm]; ``state``
    x (-) target, with per-coordinate weights ``scale`` (2 nv); ``foot_translation``
    p_frame(q) - target [m]; ``foot_placement`` log6(target^-1 oMf(q)) [m, rad];
    ``foot_velocity`` world-aligned frame twist [m/s, rad/s]. Every backend turns the same
    terms into its own residuals, and :func:`solver.ocp.paper_cost.paper_cost` evaluates them
    on any trajectory.
    """

    name: str
    kind: TermKind
    weight: float
    target: Any = None
    frame: str | None = None
    scale: NDArray[np.float64] | None = None
