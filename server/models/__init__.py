"""ORM models, one module per table; importing this package registers them all."""

from server.models.approval import Approval
from server.models.audit_entry import AuditEntry
from server.models.auth_session import AuthSession, LoginFailure
from server.models.job import Job, JobState
from server.models.motion_request import MotionRequest, MotionType
from server.models.patient import Patient, patient_therapists
from server.models.therapy_session import SessionLog, SessionState, TherapySession
from server.models.trajectory import Trajectory
from server.models.user import Role, User

__all__ = [
    "Approval",
    "AuditEntry",
    "AuthSession",
    "Job",
    "JobState",
    "LoginFailure",
    "MotionRequest",
    "MotionType",
    "Patient",
    "Role",
    "SessionLog",
    "SessionState",
    "TherapySession",
    "Trajectory",
    "User",
    "patient_therapists",
]
