"""Session reports and exports: the PDF report, CSV, MCAP, the raw CAN log, and a patient's
progress report (docs/reports.md).

Who reads what: reports (they name the patient and the therapist) go to the patient's
therapists; the technical exports (pseudonymous samples and frames) also to engineers, who
debug the robot. Every read is audited (``report.*`` / ``export.*``: who, which object,
which format). Exports are streamed; a session that has not ended answers 409.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from fastapi import APIRouter, Response
from fastapi.responses import StreamingResponse

from server.api import access
from server.api.deps import DatabaseDep, SettingsDep, Therapist, TherapistOrEngineer
from server.api.login import Caller
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.audit import chain
from server.db.sessions import Database
from server.reports.can_log import open_can_log, stream_file
from server.reports.csv_export import stream_csv
from server.reports.mcap_export import stream_mcap
from server.reports.progress_pdf import load_progress, render_progress_report
from server.reports.session_facts import require_ran, session_facts
from server.reports.session_pdf import load_report, render_session_report

router = APIRouter(tags=["reports"], responses=ERROR_RESPONSES)


def _binary(media_type: str, description: str) -> dict[int | str, dict[str, Any]]:
    schema = {"type": "string", "format": "binary"}
    return {200: {"content": {media_type: {"schema": schema}}, "description": description}}


def _audit(db: Database, user: Caller, action: str, target: str, file_format: str) -> None:
    with db.transaction("durable") as session:
        chain.append(session, action, actor=user, target=target, details={"format": file_format})


def _attachment(name: str) -> dict[str, str]:
    return {"Content-Disposition": f'attachment; filename="{name}"'}


@router.get(
    "/sessions/{session_id}/report.pdf",
    response_class=Response,
    responses=_binary("application/pdf", "The session report (the same for the same session)"),
)
def session_report(session_id: PathId, user: Therapist, db: DatabaseDep) -> Response:
    """The session's report: who, what, approval, outcome, reference vs measured per
    actuator group, tracking error, range of motion, events (409 before the session ended)."""
    with db.session("read") as session:
        therapy = access.therapy_session_for(session, user, session_id)
        report = load_report(session, db, therapy)
    pdf = render_session_report(report)
    _audit(db, user, "report.session", f"session:{session_id}", "pdf")
    return Response(
        pdf,
        media_type="application/pdf",
        headers=_attachment(f"session-{session_id}-report.pdf"),
    )


@router.get(
    "/patients/{patient_id}/progress.pdf",
    response_class=Response,
    responses=_binary("application/pdf", "The patient's progress over their ended sessions"),
)
def progress_report(patient_id: PathId, user: Therapist, db: DatabaseDep) -> Response:
    """One row and one point per ended session of the patient (409 before the first)."""
    with db.session("read") as session:
        patient = access.patient_for(session, user, patient_id)
        reports = load_progress(session, db, patient)
        code = patient.code
    created = max(r.facts.ended_at or r.facts.date for r in reports)
    pdf = render_progress_report(code, reports, created)
    _audit(db, user, "report.progress", f"patient:{patient_id}", "pdf")
    return Response(
        pdf,
        media_type="application/pdf",
        headers=_attachment(f"patient-{patient_id}-progress.pdf"),
    )


def _ended_session(db: Database, user: Caller, session_id: int) -> None:
    with db.session("read") as session:
        require_ran(access.therapy_session_for(session, user, session_id, engineers=True))


@router.get(
    "/sessions/{session_id}/export.csv",
    response_class=Response,
    responses=_binary("text/csv", "time_s, then reference and measured per channel (SI units)"),
)
def export_csv(session_id: PathId, user: TherapistOrEngineer, db: DatabaseDep) -> Response:
    """The session's samples as CSV, streamed batch by batch."""
    _ended_session(db, user, session_id)
    _audit(db, user, "export.session", f"session:{session_id}", "csv")
    return StreamingResponse(
        stream_csv(db, session_id),
        media_type="text/csv",
        headers=_attachment(f"session-{session_id}.csv"),
    )


@router.get(
    "/sessions/{session_id}/export.mcap",
    response_class=Response,
    responses=_binary("application/octet-stream", "MCAP file, JSON messages (Foxglove opens it)"),
)
def export_mcap(session_id: PathId, user: TherapistOrEngineer, db: DatabaseDep) -> Response:
    """Reference and measured signals, supervisor events and state, planned joints as MCAP."""
    with db.session("read") as session:
        therapy = access.therapy_session_for(session, user, session_id, engineers=True)
        facts = session_facts(session, therapy)
    _audit(db, user, "export.session", f"session:{session_id}", "mcap")
    return StreamingResponse(
        stream_mcap(db, facts),
        media_type="application/octet-stream",
        headers=_attachment(f"session-{session_id}.mcap"),
    )


def _can_log(session_id: int, user: Caller, db: Database, settings: SettingsDep) -> Response:
    with db.session("read") as session:
        access.therapy_session_for(session, user, session_id, engineers=True)
    path, size = open_can_log(settings.data_dir, session_id)
    _audit(db, user, "export.session", f"session:{session_id}", "blf")
    pieces: Iterator[bytes] = stream_file(path, size)
    return StreamingResponse(
        pieces,
        media_type="application/octet-stream",
        headers={"Content-Length": str(size), **_attachment(path.name)},
    )


@router.get(
    "/sessions/{session_id}/can.blf",
    response_class=Response,
    responses=_binary("application/octet-stream", "python-can BLF file (can.LogReader reads it)"),
)
def can_log(
    session_id: PathId, user: TherapistOrEngineer, db: DatabaseDep, settings: SettingsDep
) -> Response:
    """The session's raw CAN traffic as the supervisor recorded it (404 when it recorded
    none); while the robot still holds after the session, as written so far."""
    return _can_log(session_id, user, db, settings)


@router.get("/sessions/{session_id}/can-log", include_in_schema=False, response_class=Response)
def can_log_old_name(
    session_id: PathId, user: TherapistOrEngineer, db: DatabaseDep, settings: SettingsDep
) -> Response:
    """The former name of ``can.blf``, kept for clients that use it."""
    return _can_log(session_id, user, db, settings)
