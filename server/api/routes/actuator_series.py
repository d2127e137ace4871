"""Actuator-space series of a trajectory (the full model's 20 actuators), for plots.

Out of the OpenAPI schema for the reason given in ``server/api/routes/motion_types.py``.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from console.actuator_series import actuator_series
from server.api import access
from server.api.deps import ReadSession, TherapistOrEngineer
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.console import ActuatorSeriesPublic
from server.errors import Conflict
from server.models import Patient
from solver.errors import SolverError
from solver.memo import Memo
from solver.model.errors import ModelError

router = APIRouter(prefix="/trajectories", tags=["trajectories"], responses=ERROR_RESPONSES)


_CACHE_SIZE = 16
_cache: Memo[tuple[str, float, float], Any] = Memo(_CACHE_SIZE)


def _cached(content_hash: str, file: bytes, wearer: dict[str, float]) -> Any:
    """The series of a file, kept for the last ``_CACHE_SIZE`` (hash, wearer) pairs."""
    key = (content_hash, wearer["height_m"], wearer["body_mass_kg"])
    return _cache.get(key, lambda: actuator_series(file, wearer))


@router.get("/{trajectory_id}/actuator-series", include_in_schema=False)
def get_actuator_series(
    trajectory_id: PathId, user: TherapistOrEngineer, session: ReadSession
) -> ActuatorSeriesPublic:
    """Actuator positions over time through the full series-parallel model."""
    trajectory = access.trajectory_for(session, user, trajectory_id)
    wearer = session.get(Patient, trajectory.patient_id).wearer
    try:
        computed = _cached(trajectory.content_hash, trajectory.file, wearer)
    except (SolverError, ModelError) as error:
        raise Conflict(
            f"the actuator plot cannot be computed for this trajectory: {error}"
        ) from error
    return ActuatorSeriesPublic(trajectory_id=trajectory.id, **computed)
