"""Per-interval weight of the acceleration cost: the running weight, raised smoothly around
every contact switch so that the acceleration does not jump there.

Within a phase the dynamics and the references are smooth, and so are the accelerations. At
a lift-off or a touch-down the contact set changes, and an optimiser that pays a constant
weight for |a|^2 lets the acceleration jump there: the fddp walk's spine_y went from
+0.86 to -0.41 m/s^2 in one knot at every lift-off. A jump Delta a is a jerk Delta a / dt,
so for the same jump the jerk doubles when the time step halves (25 m/s^3 at dt = 0.05 s,
51 m/s^3 at 0.025 s, bound 40): the knot-level figure grows without limit as dt -> 0.

A jerk cost couples two intervals, which a DDP stage cannot express without an augmented
state. What it can express is a weight that depends on time: w(t) = smoothness +
switch_smoothness (1 - s(d / switch_window_s)) with d the time from the interval's middle to
the nearest contact switch and s the minimum-jerk step of :mod:`solver.ocp.profiles` (w = the
plain ``smoothness`` beyond the window). The acceleration is then pulled to zero at the
switch on both sides, so the jump vanishes, and it leaves zero gradually over a window of
fixed *time*: the cost is an integral (times dt per interval), so the motion and its jerk do
not depend on the time step. A weight on only the two intervals next to each switch was
tried: the jump moved one knot earlier (0.94 -> -0.18 m/s^2 at dt = 0.025 s).
Both backends use these weights, so their objectives stay the same (casadi also bounds the
jerk itself as hard rows, :mod:`solver.ocp.casadi_jerk`). ``switch_smoothness`` is 0 by
default: at 300 over 0.15 s the fddp walk at dt = 0.025 s passes, but the swing foot flies
lower and the casadi walk's doubled-gain replay lands it early (docs/ocp.md, "Smoothness").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from solver.ocp.costs import CostWeights
from solver.ocp.profiles import smooth_step


def switch_times_s(contacts: Sequence[tuple[str, ...]], time_step_s: float) -> list[float]:
    """Times [s] of the nodes at which the contact set changes (a lift-off or a touch-down)."""
    return [
        k * time_step_s for k in range(1, len(contacts)) if set(contacts[k]) != set(contacts[k - 1])
    ]


def acceleration_weights(
    contacts: Sequence[tuple[str, ...]], time_step_s: float, weights: CostWeights
) -> list[float]:
    """Weight [1/(m/s^2 or rad/s^2)^2] of 0.5 |a_k|^2 on each interval k (module docstring)."""
    switches = np.array(switch_times_s(contacts, time_step_s))
    result = []
    for k in range(len(contacts)):
        weight = weights.smoothness
        if switches.size:
            distance = float(np.abs((k + 0.5) * time_step_s - switches).min())
            if distance < weights.switch_window_s:
                share = 1.0 - smooth_step(distance / weights.switch_window_s)
                weight += weights.switch_smoothness * share
        result.append(weight)
    return result
