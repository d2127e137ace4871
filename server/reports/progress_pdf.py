"""A patient's progress over their sessions: one row and one point per ended session."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.db.sessions import Database
from server.errors import Conflict
from server.models import Patient, SessionState, TherapySession
from server.reports import figures
from server.reports.pdf_layout import ReportPdf, stamp
from server.reports.session_facts import session_facts
from server.reports.session_pdf import SessionReport, milli
from server.reports.tracking import read_signals

ENDED = (SessionState.COMPLETED, SessionState.ABORTED)


class NoSessionRan(Conflict):
    """A progress report of a patient none of whose sessions has ended yet."""

    code = "no_session_ran"

    def __init__(self, patient_id: int) -> None:
        super().__init__(
            f"patient {patient_id} has no completed or stopped session yet: "
            "there is no progress to report",
            field="patient_id",
        )
        self.patient_id = patient_id


def load_progress(session: Session, db: Database, patient: Patient) -> list[SessionReport]:
    """Every ended session of ``patient``, oldest first (NoSessionRan when none)."""
    sessions = session.scalars(
        select(TherapySession)
        .where(TherapySession.patient_id == patient.id, TherapySession.state.in_(ENDED))
        .order_by(TherapySession.id)
    ).all()
    if not sessions:
        raise NoSessionRan(patient.id)
    # two plotted points per session: the figures need none, the tracking needs every row
    return [
        SessionReport(session_facts(session, t), read_signals(db, t.id, max_points=2))
        for t in sessions
    ]


def worst(report: SessionReport, group: str) -> float:
    """The largest |tracking error| of a group's actuators [m or rad] (0 without samples)."""
    values = [t.max for t in report.signals.tracking if t.group == group]
    return max(values) if values else 0.0


def progress_rows(reports: Sequence[SessionReport]) -> list[tuple[str, ...]]:
    """The table's rows, one per session."""
    rows = []
    for r in reports:
        done, planned = r.facts.steps(r.reached_s)
        knee, _ = milli(worst(r, "knee"), "m")
        hip, _ = milli(worst(r, "hip"), "rad")
        rows.append(
            (
                str(r.facts.session_id),
                stamp(r.facts.date)[:16],
                r.facts.kind,
                r.facts.outcome.state if r.facts.outcome.state == "completed" else "stopped",
                f"{r.duration_s:.1f}" if r.duration_s is not None else "-",
                f"{r.executed_percent:.0f}",
                f"{done}/{planned}",
                knee,
                hip,
            )
        )
    return rows


def render_progress_report(code: str, reports: Sequence[SessionReport], created: datetime) -> bytes:
    """The progress PDF of patient ``code``; ``created`` is its fixed creation date."""
    pdf = ReportPdf(f"Progress report {code}", created)
    pdf.add_page()
    pdf.heading(f"Progress report - patient {code}", 15)
    completed = sum(r.facts.outcome.state == "completed" for r in reports)
    pdf.facts(
        [
            ("Patient code", code),
            (
                "Sessions",
                f"{len(reports)} ended: {completed} completed, {len(reports) - completed} stopped",
            ),
            ("Period", f"{stamp(reports[0].facts.date)} to {stamp(reports[-1].facts.date)}"),
        ]
    )
    pdf.ln(2)
    png = figures.progress_figure(
        [f"#{r.facts.session_id} {r.facts.kind}" for r in reports],
        [r.executed_percent for r in reports],
        [r.facts.outcome.state == "completed" for r in reports],
        [worst(r, "knee") * 1e3 for r in reports],
        [worst(r, "hip") * 1e3 for r in reports],
    )
    pdf.image(png, w=180)
    pdf.ln(2)
    pdf.heading("Sessions", 11)
    pdf.grid(
        (
            "session",
            "date",
            "motion",
            "outcome",
            "duration [s]",
            "executed [%]",
            "steps",
            "knee max [mm]",
            "hip max [mrad]",
        ),
        progress_rows(reports),
        (15, 28, 15, 19, 20, 20, 14, 22, 24),
        size=7,
    )
    pdf.ln(3)
    pdf.heading("How each motion ended", 11)
    pdf.grid(
        ("session", "motion", "outcome"),
        [(str(r.facts.session_id), r.facts.kind, r.facts.outcome.reason) for r in reports],
        (15, 15, 150),
        size=7,
    )
    return bytes(pdf.output())
