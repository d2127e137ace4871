"""Normal-force bounds of every contact interval: a minimum load, and the load-transfer ramps.

A sole in contact carries at least ``min_normal_force_n``, except around a lift-off or a
touch-down of a walk: there its normal force is bounded above by the ramp
``W d / load_transfer_s`` (W the total weight [N], d [s] the time from the interval's middle
to the lift-off, or from the touch-down to the interval's middle), so the load leaves a sole
linearly over ``load_transfer_s`` before it lifts and comes back the same way after it
lands, instead of jumping (issue 11). Inside a ramp the lower bound is half the ramp value,
capped by the minimum load and never below MIN_CONTACT_FORCE_N, the 1 N both backends have
always required of a contact (below it a sole is unloaded), unless half the ramp is less.
Sit and stand have no lift-off: the minimum load holds throughout. The validation recomputes
these bounds from the trajectory's contact flags with the same function.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

MIN_CONTACT_FORCE_N = 1.0


def _ramp_distance_s(
    contacts: Sequence[tuple[str, ...]], k: int, sole: str, time_step_s: float
) -> float:
    """Time [s] from the middle of interval k to the nearest lift-off or touch-down of
    ``sole`` within its current contact (inf if that contact neither starts nor ends one)."""
    distance = np.inf
    start = k
    while start > 0 and sole in contacts[start - 1]:
        start -= 1
    if start > 0:  # the contact began with a touch-down (not at the motion start)
        distance = (k - start + 0.5) * time_step_s
    end = k
    while end + 1 < len(contacts) and sole in contacts[end + 1]:
        end += 1
    if end + 1 < len(contacts):  # the sole lifts after interval ``end``
        distance = min(distance, (end - k + 0.5) * time_step_s)
    return float(distance)


def normal_force_bounds(
    contacts: Sequence[tuple[str, ...]], time_step_s: float, params: object, weight_n: float
) -> list[dict[str, tuple[float, float]]]:
    """Per interval, per contact sole, the (lower, upper) normal-force bound in [N].

    contacts: the soles in contact over each interval; params: the motion parameters
    (``min_normal_force_n``, and ``load_transfer_s`` for a walk); weight_n: m g in [N].
    """
    minimum = float(params.min_normal_force_n)  # type: ignore[attr-defined]
    ramp_s = float(getattr(params, "load_transfer_s", 0.0))
    result = []
    for k, soles in enumerate(contacts):
        bounds = {}
        for sole in soles:
            distance = _ramp_distance_s(contacts, k, sole, time_step_s)
            if ramp_s > 0.0 and distance < ramp_s:
                upper = weight_n * distance / ramp_s
                lower = max(MIN_CONTACT_FORCE_N, min(minimum, 0.5 * upper))
                bounds[sole] = (min(lower, 0.5 * upper), upper)
            else:
                bounds[sole] = (minimum, np.inf)
        result.append(bounds)
    return result
