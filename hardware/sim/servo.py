"""The servo plant of one simulated actuator: a drive position loop on a loaded inertia.

    m xdd = F - F_load - b xd,    F = clamp(K_p (x_ref - x) + K_d (v_ref - xd) + F_ff, +-F_max)

with K_p = m w^2 and K_d = 2 zeta m w for a position loop of bandwidth w = 2 pi f_bw
(critically damped, zeta = 1). Without feed-forward a steady load F_load deflects the axis by
F_load / K_p: this is the lag of the knee under load that the paper observed. The velocity
is clamped to the Table I limit, the force to the Table I limit (either sets the drive's
'internal limit active' bit), the position to the range of motion (end stops). Integration
is semi-implicit Euler with steps of at most 1 ms.

Units: m, m/s, N on linear axes; rad, rad/s, Nm on rotary ones; m in kg or kg m^2.
"""

from __future__ import annotations

import math

from solver.model.limits import ActuatorSpec

BANDWIDTH_HZ = 10.0  # closed position loop of every drive
DAMPING_RATIO = 1.0
MAX_STEP_S = 0.001
TWO_PI_BANDWIDTH = 2.0 * math.pi * BANDWIDTH_HZ
# reflected inertia at the joint (motor rotor through screw or gear): documented guesses
INERTIA = {"linear": 20.0, "hip": 0.5, "ankle": 0.05}  # kg, kg m^2, kg m^2
FRICTION_PER_INERTIA = 2.0  # viscous friction b / m in [1/s]
END_STOP_MARGIN = 0.002  # m or rad beyond the Table I range


class ServoAxis:
    """State (x, v, force) and parameters of one axis; see the module docstring.

    The loop constants of :meth:`step` are computed once per period and fault scale:
    setting ``gain_scale`` or ``force_scale`` (fault injection) invalidates them.
    """

    __slots__ = (
        "_force_scale",
        "_gain_scale",
        "_gains",
        "_period_s",
        "force",
        "force_limit",
        "limited",
        "lower",
        "mass",
        "upper",
        "v",
        "velocity_limit",
        "x",
    )

    def __init__(
        self,
        mass: float,
        force_limit: float,
        velocity_limit: float,
        lower: float,
        upper: float,
        x: float = 0.0,
        v: float = 0.0,
        force: float = 0.0,
        gain_scale: float = 1.0,
        force_scale: float = 1.0,
        limited: bool = False,
    ) -> None:
        self.mass = mass
        self.force_limit = force_limit
        self.velocity_limit = velocity_limit
        self.lower = lower
        self.upper = upper
        self.x = x
        self.v = v
        self.force = force
        self._gain_scale = gain_scale  # fault injection: < 1 makes the drive lag
        self._force_scale = force_scale  # fault injection: < 1 saturates the drive early
        self.limited = limited
        self._period_s = math.nan  # the period [s] the cached loop constants are for
        self._gains: tuple = ()

    def __repr__(self) -> str:
        return (
            f"ServoAxis(mass={self.mass!r}, x={self.x!r}, v={self.v!r}, force={self.force!r}, "
            f"gain_scale={self._gain_scale!r}, force_scale={self._force_scale!r})"
        )

    @property
    def gain_scale(self) -> float:
        """Scale of the position-loop bandwidth (fault injection: < 1 makes the drive lag)."""
        return self._gain_scale

    @gain_scale.setter
    def gain_scale(self, value: float) -> None:
        self._gain_scale = value
        self._period_s = math.nan  # recompute the loop constants at the next step

    @property
    def force_scale(self) -> float:
        """Scale of the force limit (fault injection: < 1 saturates the drive early)."""
        return self._force_scale

    @force_scale.setter
    def force_scale(self, value: float) -> None:
        self._force_scale = value
        self._period_s = math.nan

    @classmethod
    def for_actuator(cls, spec: ActuatorSpec, x0: float) -> ServoAxis:
        """The plant of a Table I actuator at rest at ``x0``."""
        key = "linear" if spec.kind == "linear" else ("hip" if "hip" in spec.name else "ankle")
        return cls(INERTIA[key], spec.limit, spec.max_velocity, spec.lower, spec.upper, x=x0)

    def step(
        self, period_s: float, x_from: float, x_to: float, f_ff: float, f_load: float
    ) -> float:
        """Advance by ``period_s`` while the set-point ramps from ``x_from`` to ``x_to``
        (drive-side linear interpolation); returns the reference at the end."""
        if period_s != self._period_s:  # also after a fault scale changed (NaN)
            self._gains = self._loop_constants(period_s)
            self._period_s = period_s
        steps, dt, kp, kd, limit, v_max, x_low, x_high, friction, m = self._gains
        ramp = x_to - x_from
        v_ref = ramp / period_s
        x, v = self.x, self.v
        limited = False
        force = self.force
        for k in range(1, steps + 1):
            force = kp * (x_from + ramp * k / steps - x) + kd * (v_ref - v) + f_ff
            if force > limit:
                force, limited = limit, True
            elif force < -limit:
                force, limited = -limit, True
            v += (force - f_load - friction * v) / m * dt
            if v > v_max:
                v, limited = v_max, True
            elif v < -v_max:
                v, limited = -v_max, True
            x += v * dt
            if x < x_low:
                x, v = x_low, 0.0
            elif x > x_high:
                x, v = x_high, 0.0
        self.x, self.v, self.force, self.limited = x, v, force, limited
        return x_to

    def _loop_constants(self, period_s: float) -> tuple:
        """Steps and step [s], K_p, K_d, force and velocity limits, end stops, friction and
        inertia for ``period_s`` and the current fault scales (recomputed when they change)."""
        steps = max(1, math.ceil(period_s / MAX_STEP_S - 1e-9))
        w = TWO_PI_BANDWIDTH * self.gain_scale
        m = self.mass
        return (
            steps,
            period_s / steps,
            m * w * w,
            2.0 * DAMPING_RATIO * m * w,
            self.force_limit * self.force_scale,
            self.velocity_limit,
            self.lower - END_STOP_MARGIN,
            self.upper + END_STOP_MARGIN,
            FRICTION_PER_INERTIA * m,
            m,
        )

    def hold(self) -> None:
        """Power off with the brake applied: the axis stands still, the brake takes any load."""
        self.v = 0.0
        self.force = 0.0
        self.limited = False
