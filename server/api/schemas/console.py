"""Bodies of the console's routes: motion-type forms and actuator-space series."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel


class ParameterPublic(BaseModel):
    """One motion parameter as the solver defines it (``solver.ocp.params``)."""

    name: str
    kind: Literal["number", "integer", "choice", "text"]
    default: Any
    lower: float | None
    upper: float | None
    unit: str
    help: str
    choices: list[str]
    optional: bool


class BackendPublic(BaseModel):
    """A solver backend and what it is good for."""

    name: str
    help: str


class MotionTypePublic(BaseModel):
    """A motion type: its parameters (in order) and the backends that solve it."""

    name: str
    label: str
    description: str
    parameters: list[ParameterPublic]
    backends: list[BackendPublic]
    default_backend: str


class ActuatorSeriesPublic(BaseModel):
    """Actuator positions over time (``t`` in [s]); ``None`` where the model refuses a node."""

    trajectory_id: int
    series: dict[str, list[float | None]]
    limits: dict[str, list[float]]
    units: dict[str, str]
