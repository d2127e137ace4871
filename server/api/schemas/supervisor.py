"""Bodies of the hardware supervisor's routes."""

from __future__ import annotations

from pydantic import BaseModel


class FaultPublic(BaseModel):
    """One fault: its class (``code``), the actuator concerned, the message, when [s]."""

    code: str
    actuator: str | None
    message: str
    at: float


class LastStopPublic(BaseModel):
    """When the supervisor got the last stop request and when the loop sent the first
    frames after it, on the supervisor's monotonic clock [s] (``time.perf_counter``)."""

    requested_at_s: float
    sent_at_s: float


class SupervisorPublic(BaseModel):
    """The supervisor's lifecycle state, the loaded session, the loop rate [Hz], faults."""

    state: str
    session_id: int | None
    rate_hz: float
    faults: list[FaultPublic]
    last_stop: LastStopPublic | None = None


class CheckPublic(BaseModel):
    """One pre-flight check: the measured or computed value, its limit, whether it passed."""

    value: float
    limit: float
    passed: bool


class PreflightPublic(BaseModel):
    """The pre-flight report; ``detail`` names the worst actuator or bus of a check."""

    passed: bool
    checks: dict[str, CheckPublic]
    detail: dict[str, str]


class ArmPublic(BaseModel):
    """The state after arming and the pre-flight that allowed it."""

    state: str
    preflight: PreflightPublic


class StopPublic(BaseModel):
    """The state when the stop was handed to the loop, and which stop it asked for."""

    state: str
    requested: str


class HeartbeatPublic(BaseModel):
    """How long [s] the console's liveness token lives; renew it well before."""

    expires_in_s: float


class PosePublic(BaseModel):
    """The measured actuator positions and the independent joints they give [m, rad], and
    the soles on the floor (those of the motion's row the robot holds or plays)."""

    state: str
    actuators: dict[str, float]
    joints: dict[str, float]
    soles_in_contact: list[str]
