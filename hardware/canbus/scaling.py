"""Units on the wire: the one place that converts SI values to drive units and back.

- position (0x6064, 0x607A, INT32) in counts: 1e6 counts per m on the linear actuators
  (1 um), 2**20 / (2 pi) counts per rad on the rotary ones (a 20-bit encoder per turn of
  the joint, about 6 urad);
- velocity (0x606C, INT32) in counts per s, the same factor;
- force / torque (0x6077, 0x60B2, INT16) in per mille of the rated force / torque 0x6076,
  which is the actuator's Table I limit (0.57 N on a spine actuator, 0.662 N on a knee,
  0.176 Nm on a hip motor, 0.028 Nm on an ankle motor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.model.limits import ActuatorSpec

LINEAR_COUNTS_PER_M = 1_000_000.0
ROTARY_COUNTS_PER_RAD = 2**20 / (2.0 * math.pi)
FORCE_UNITS_PER_RATED = 1000.0  # per mille


@dataclass(frozen=True)
class AxisScaling:
    """Conversion factors of one actuator.

    counts_per_unit: position counts per m (linear) or rad (rotary); force_per_unit: N or
    Nm per force unit (per mille of the rated value ``rated_force``, N or Nm).
    """

    counts_per_unit: float
    force_per_unit: float
    rated_force: float
    unit: str
    force_unit: str


def axis_scaling(spec: ActuatorSpec) -> AxisScaling:
    """Scaling of a Table I actuator (see the module docstring)."""
    linear = spec.kind == "linear"
    return AxisScaling(
        counts_per_unit=LINEAR_COUNTS_PER_M if linear else ROTARY_COUNTS_PER_RAD,
        force_per_unit=spec.limit / FORCE_UNITS_PER_RATED,
        rated_force=spec.limit,
        unit="m" if linear else "rad",
        force_unit="N" if linear else "Nm",
    )


def rated_force_milli(spec: ActuatorSpec) -> int:
    """0x6076 of an actuator: its Table I limit in mN or mNm."""
    return round(spec.limit * 1000.0)
