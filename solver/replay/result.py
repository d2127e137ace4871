"""What a replay measured, and the limits a trajectory must meet in it."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

# Judged limits (issue 11): the simulated CoM follows the plan within 2 cm; a sole in contact
# slides at most 5 mm; each sole ends within 1 cm of its planned placement, the tolerance of
# the plan's own landing check (validation.TARGET_TOLERANCE_M).
COM_ERROR_LIMIT_M = 0.02
SLIP_LIMIT_M = 0.005
FINAL_SOLE_ERROR_LIMIT_M = 0.01
# A fall: the CoM 10 cm away from the plan or the pelvis tilted 0.5 rad (29 deg) from it;
# the simulation stops there.
FALL_COM_ERROR_M = 0.10
FALL_TILT_RAD = 0.5
# Contact state against the plan: a sole planned in contact whose frame is more than 5 mm
# above the floor, or a sole planned in the air that carries more than 50 N (a sixth of the
# robot's weight: the swing foot pushes on the floor), is a mismatch; the moments around a
# planned switch are excused (simulate.judged_intervals, LANDING_WINDOW_S).
LIFTED_HEIGHT_M = 0.005
UNPLANNED_LOAD_N = 50.0
LANDING_WINDOW_S = 0.1


@dataclass(frozen=True)
class ReplayResult:
    """Figures of one forward simulation.

    fell: whether the robot fell (see FALL_*); fell_at_s: when [s], else None;
    com_error_max_m: largest |c_sim - c_plan| [m] at the nodes (and over the final hold);
    slip_max_m: largest horizontal motion [m] of a sole during one planned contact;
    final_sole_error_max_m: largest distance [m] between a sole's simulated and planned
    final placement; contact_mismatches: intervals whose simulated contact state contradicts
    the plan (see LIFTED_HEIGHT_M, UNPLANNED_LOAD_N); peak_effort_share: largest
    |drive force| / effort limit; gain_scale: factor on the PD gains; simulated_s: simulated
    time [s] (the motion plus the final hold, less if it fell).
    """

    fell: bool
    fell_at_s: float | None
    com_error_max_m: float
    slip_max_m: float
    final_sole_error_max_m: float
    contact_mismatches: int
    peak_effort_share: float
    gain_scale: float
    simulated_s: float

    @property
    def passed(self) -> bool:
        """Whether every replay figure is within its limit."""
        return (
            not self.fell
            and self.com_error_max_m <= COM_ERROR_LIMIT_M
            and self.slip_max_m <= SLIP_LIMIT_M
            and self.final_sole_error_max_m <= FINAL_SOLE_ERROR_LIMIT_M
            and self.contact_mismatches == 0
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return asdict(self)
