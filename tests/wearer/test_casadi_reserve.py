"""casadi leaves the joint controllers a torque reserve, and the heavy sit it kept failing
replays (docs/wearer.md, "The 1.95 m / 110 kg casadi sit").

Without the reserve, casadi planned the 1.95 m / 110 kg sit at 0.13 of support with
``spine_pitch`` at 57.0 of its 57 Nm over the last 0.36 s, in a final posture that needs
56.98 Nm to hold; the replay's drive saturated and the upper body fell 0.48 rad forward in
the final hold (CoM error 66.9 mm; 70.9 mm on the coarse sit below). The coarse sit (dt 0.05
s) shows the same failure in about half the time of the default one: with the reserve set to
0 the second test fails on ``replay_com_error_m`` 0.0709.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from wearer_grid import problem_of, with_support

from solver.ocp import solve
from solver.ocp.casadi_backend import TRACKING_TORQUE_RESERVE
from solver.replay.result import COM_ERROR_LIMIT_M
from solver.trajectory import Trajectory

pytestmark = pytest.mark.slow

SUPPORT = 0.13  # `exo feasibility sit --wearer-height 1.95 --wearer-mass 110`: the least


@cache
def heavy_sit() -> Trajectory:
    """The coarse 1.95 m / 110 kg sit at its least support, planned by casadi (validated)."""
    return solve(with_support(problem_of(1.95, 110.0, "sit", coarse=True), SUPPORT), "casadi")


def _torque_shares(trajectory: Trajectory) -> dict[str, float]:
    """Largest |tau| / torque limit per joint over the plan."""
    problem = problem_of(1.95, 110.0, "sit", coarse=True)
    effort = problem.exo.model.effortLimit[6:]
    shares = np.abs(trajectory.tau).max(axis=0) / effort
    return dict(zip(trajectory.joint_names, shares.tolist(), strict=True))


def test_every_planned_torque_keeps_the_tracking_reserve() -> None:
    shares = _torque_shares(heavy_sit())
    ceiling = 1.0 - TRACKING_TORQUE_RESERVE
    over = {name: share for name, share in shares.items() if share > ceiling + 1e-6}
    assert over == {}, over
    # The reserve is what binds in this sit: without it spine_pitch sat at its full limit.
    assert shares["spine_pitch"] == pytest.approx(ceiling, abs=1e-4)


def test_the_heavy_casadi_sit_passes_validation_with_the_replay() -> None:
    trajectory = heavy_sit()
    assert trajectory.stats.converged, trajectory.stats.extra["status"]
    checks = trajectory.validation["checks"]
    failed = {name: item["value"] for name, item in checks.items() if not item["passed"]}
    assert failed == {}, failed
    assert checks["replay_fell"]["value"] == 0.0
    assert checks["replay_com_error_m"]["value"] < COM_ERROR_LIMIT_M / 2
    assert checks["actuator_force_violation"]["value"] == 0.0
