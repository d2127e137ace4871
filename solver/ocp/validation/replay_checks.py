"""Replay checks: the trajectory forward-simulated in MuJoCo (:mod:`solver.replay`) with the
documented PD gains. A robot that falls in simulation, strays from the planned CoM by more
than 2 cm, slides a sole, ends off its planned footholds or touches the floor where the plan
says it does not, fails validation.
"""

from __future__ import annotations

from typing import Any

from solver.model import ExoModel
from solver.replay import replay
from solver.replay.result import COM_ERROR_LIMIT_M, FINAL_SOLE_ERROR_LIMIT_M, SLIP_LIMIT_M
from solver.trajectory.trajectory import Trajectory


def _check(value: float, limit: float) -> dict[str, Any]:
    return {"value": float(value), "limit": float(limit), "passed": bool(value <= limit)}


def replay_checks(exo: ExoModel, traj: Trajectory) -> dict[str, dict[str, Any]]:
    """``replay_fell`` (1 if it fell), ``replay_com_error_m``, ``replay_slip_m``,
    ``replay_final_sole_error_m`` and ``replay_contact_mismatches``, nominal gains."""
    result = replay(exo, traj)
    return {
        "replay_fell": _check(1.0 if result.fell else 0.0, 0.0),
        "replay_com_error_m": _check(result.com_error_max_m, COM_ERROR_LIMIT_M),
        "replay_slip_m": _check(result.slip_max_m, SLIP_LIMIT_M),
        "replay_final_sole_error_m": _check(
            result.final_sole_error_max_m, FINAL_SOLE_ERROR_LIMIT_M
        ),
        "replay_contact_mismatches": _check(result.contact_mismatches, 0.0),
    }
