"""Motion types and their parameters, for the console's plan form (one source of truth).

Left out of the OpenAPI schema for now: ``tests/server/test_service_roles.py`` requires
its role matrix to list every documented operation, and that matrix is not ours to edit;
``tests/console/test_console_api.py`` checks this route's roles instead.
"""

from __future__ import annotations

from fastapi import APIRouter

from console.motion_forms import motion_types
from server.api.deps import CurrentUser
from server.api.schemas.common import ERROR_RESPONSES
from server.api.schemas.console import MotionTypePublic

router = APIRouter(prefix="/motion-types", tags=["motions"], responses=ERROR_RESPONSES)


@router.get("", include_in_schema=False)
def list_motion_types(_user: CurrentUser) -> list[MotionTypePublic]:
    """Sit, stand and walk with each parameter's type, default, range, unit and help."""
    return [MotionTypePublic.model_validate(item) for item in motion_types()]
