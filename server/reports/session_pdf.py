"""The session report: one PDF a clinician reads at a glance (docs/reports.md).

Page 1: who, what, approval, validation, the outcome, the session's figures and the knee
actuators; then the other groups (hip, ankle, spine) as the paper's figures show them, the
tracking error per actuator, the range of motion per joint and the events timeline.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from server.db.sessions import Database
from server.models import TherapySession
from server.reports import figures
from server.reports.channels import GROUPS
from server.reports.pdf_layout import GREEN, ORANGE, ReportPdf, stamp
from server.reports.session_facts import Event, SessionFacts, session_facts
from server.reports.tracking import Signals, read_signals
from solver.ocp.params import SERVICE_SET

FIGURE_WIDTH_MM = 180
FIGURE_HEIGHT_MM = FIGURE_WIDTH_MM * 2.5 / 7.2  # figures.group_figure is 7.2 x 2.5 in
# The supervisor's tracking tolerances (docs/supervisor.md): the worst actuator is the one
# closest to its tolerance, which compares lengths with angles.
TOLERANCE = {"m": 0.015, "rad": 0.15}


@dataclass(frozen=True)
class SessionReport:
    """The facts and the signals of one ended session."""

    facts: SessionFacts
    signals: Signals

    @property
    def reached_s(self) -> float:
        """How far along the motion the reference got [s] (the planned duration at most)."""
        return min(self.signals.path_end_s, self.facts.duration_planned_s)

    @property
    def executed_percent(self) -> float:
        """Share of the planned motion executed [%]."""
        planned = self.facts.duration_planned_s
        return 100.0 * self.reached_s / planned if planned > 0 else 0.0

    @property
    def stop_after_s(self) -> float | None:
        """When the first stop or fault came, after the start [s] (supervisor clock)."""
        events = self.facts.events
        start = next((e for e in events if e.action == "start"), None)
        stop = next((e for e in events if e.action in ("stopping", "fault_stop", "fault")), None)
        if start is None or stop is None:
            return None
        if "at_s" not in start.details or "at_s" not in stop.details:
            return None
        return stop.details["at_s"] - start.details["at_s"]

    @property
    def duration_s(self) -> float | None:
        """Wall time from start to end [s] (None when the session never started)."""
        facts = self.facts
        if facts.started_at is None or facts.ended_at is None:
            return None
        return (facts.ended_at - facts.started_at).total_seconds()


def load_report(session: Session, db: Database, therapy: TherapySession) -> SessionReport:
    """The report data of an ended session (SessionNotRun otherwise)."""
    return SessionReport(session_facts(session, therapy), read_signals(db, therapy.id))


def milli(value: float, unit: str) -> tuple[str, str]:
    """A small length or angle in mm or mrad, three decimals: ``(0.123, "mm")``."""
    return f"{value * 1e3:.3f}", {"m": "mm", "rad": "mrad"}[unit]


def _params(params: dict) -> str:
    """The motion's parameters; the measured start joints (20 numbers the service filled
    in) as the words they stand for."""
    shown = {key: value for key, value in params.items() if key not in SERVICE_SET}
    if params.get("start_joints_rad") is not None:
        shown["start"] = "measured pose (20 joints stored with the motion)"
    return ", ".join(f"{key} {value}" for key, value in sorted(shown.items()))


def outcome_text(report: SessionReport) -> tuple[str, tuple[int, int, int]]:
    """The banner: what happened, by whom or which fault, when, which stop category."""
    outcome = report.facts.outcome
    if outcome.state == "completed":
        return "COMPLETED: the whole motion was executed", GREEN
    words = ["ABORTED"]
    if outcome.fault_class:
        words.append(f"by {outcome.fault_class}")
    if outcome.stopped_by:
        words.append(f"(stopped by {outcome.stopped_by})")
    if report.stop_after_s is not None:
        words.append(f"{report.stop_after_s:.2f} s after the start")
    if outcome.category is not None:
        words.append(f"- stop category {outcome.category}")
    return " ".join(words) + f"\nreason: {outcome.reason}", ORANGE


def _summary(report: SessionReport) -> list[tuple[str, str]]:
    facts, signals = report.facts, report.signals
    done, planned = facts.steps(report.reached_s)
    what = "steps" if facts.kind == "walk" else "phases"
    worst = max(signals.tracking, key=lambda t: t.max / TOLERANCE[t.unit], default=None)
    rows = [
        (
            "Duration",
            f"{report.duration_s:.1f} s from start to end"
            if report.duration_s is not None
            else "-",
        ),
        (
            "Motion executed",
            f"{report.reached_s:.2f} s of {facts.duration_planned_s:.2f} s of the path "
            f"({report.executed_percent:.0f} %)",
        ),
        ("Recorded", f"{signals.end_s:.2f} s of motion, {signals.rows} control cycles"),
        (f"{what.capitalize()} completed", f"{done} of {planned}"),
        (
            "Gaps in the log",
            "none"
            if not signals.gaps
            else "; ".join(f"{g.duration_s:.2f} s from {g.from_s:.2f} s" for g in signals.gaps),
        ),
    ]
    if worst is not None:
        value, unit = milli(worst.max, worst.unit)
        rows.append(
            (
                "Worst tracking",
                f"{worst.actuator} (nearest its tolerance): {value} {unit} "
                f"at {worst.max_at_s:.2f} s",
            )
        )
    return rows


def _figure(pdf: ReportPdf, signals: Signals, group: str) -> None:
    members = [t for t in signals.tracking if t.group == group]
    if not members or signals.rows == 0:
        pdf.heading(f"{group} actuators: no samples recorded", 10)
        return
    if pdf.get_y() + FIGURE_HEIGHT_MM + 8 > pdf.page_break_trigger:
        pdf.add_page()  # keep the heading with its figure
    pdf.heading(f"Reference vs measured: {group} actuators", 10)
    png = figures.group_figure(signals, group, members[0].unit)
    pdf.image(png, w=FIGURE_WIDTH_MM)
    pdf.ln(2)


def render_session_report(report: SessionReport) -> bytes:
    """The PDF bytes; the same report always gives the same bytes."""
    facts, signals = report.facts, report.signals
    pdf = ReportPdf(f"Session report {facts.session_id}", facts.date)
    pdf.add_page()
    pdf.heading(f"Session report - session {facts.session_id}", 15)
    pdf.ln(1)
    validation = "passed" if facts.validation_passed else "FAILED"
    failed = f"; failed: {', '.join(facts.checks_failed)}" if facts.checks_failed else ""
    pdf.facts(
        [
            ("Patient code", facts.patient_code),
            ("Date", stamp(facts.date)),
            ("Therapist", f"{facts.therapist} (scheduled by {facts.scheduled_by})"),
            ("Motion", f"{facts.kind}, planned {facts.duration_planned_s:.2f} s"),
            ("Parameters", _params(facts.params)),
            ("Approval", f"by {facts.approval_by} at {stamp(facts.approval_at)}"),
            ("Content hash", f"SHA-256 {facts.content_hash}"),
            ("Validation", f"{validation}: {facts.checks_passed} checks passed{failed}"),
        ]
    )
    pdf.ln(2)
    text, color = outcome_text(report)
    pdf.banner(text, color)
    pdf.ln(2)
    pdf.facts(_summary(report))
    pdf.ln(2)
    _figure(pdf, signals, GROUPS[0])
    for group in GROUPS[1:]:
        _figure(pdf, signals, group)
    _tracking_table(pdf, signals)
    _range_table(pdf, report)
    _events_table(pdf, report)
    return bytes(pdf.output())


def _tracking_table(pdf: ReportPdf, signals: Signals) -> None:
    pdf.add_page()
    pdf.heading("Tracking error per actuator (measured - reference, every recorded row)", 11)
    rows = []
    for t in signals.tracking:
        rms, unit = milli(t.rms, t.unit)
        peak, _ = milli(t.max, t.unit)
        reached, _ = milli(t.measured_max - t.measured_min, t.unit)
        rows.append((t.actuator, t.group, rms, peak, unit, f"{t.max_at_s:.2f}", reached))
    pdf.grid(
        ("actuator", "group", "RMS", "max", "unit", "max at [s]", "measured range"),
        rows,
        (46, 16, 20, 20, 14, 20, 28),
    )
    pdf.ln(4)


def _range_table(pdf: ReportPdf, report: SessionReport) -> None:
    pdf.heading("Range of motion per joint (planned path over the part executed)", 11)
    rows = [
        (r.joint, f"{r.low:.4f}", f"{r.high:.4f}", f"{r.reached:.4f}", f"{r.planned:.4f}", r.unit)
        for r in report.facts.joint_ranges(report.reached_s)
    ]
    pdf.grid(("joint", "min", "max", "reached", "planned", "unit"), rows, (50, 22, 22, 22, 22, 14))
    pdf.ln(4)


def _events_table(pdf: ReportPdf, report: SessionReport) -> None:
    facts = report.facts
    pdf.heading("Events", 11)
    start_event = next((e for e in facts.events if e.action == "start"), None)
    rows = [
        (
            stamp(e.at),
            _after_start(e, start_event),
            e.action,
            e.actor or "-",
            e.text,
        )
        for e in facts.events
    ]
    pdf.grid(
        ("time", "after start [s]", "event", "who", "details"), rows, (38, 20, 22, 20, 80), size=7
    )


def _after_start(event: Event, start: Event | None) -> str:
    """Seconds after the start, from the supervisor's own clock (``at_s``; audit times have
    whole seconds); ``-`` for entries written outside the loop."""
    if start is None or "at_s" not in event.details or "at_s" not in start.details:
        return "-"
    return f"{event.details['at_s'] - start.details['at_s']:+.2f}"
