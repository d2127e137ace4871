"""The page furniture both PDFs share: fpdf2 document, header, key-value rows, tables.

Reproducible: the creation date is the session's (not the time of rendering), fonts are
the PDF core fonts (nothing embedded that could change), and figures are PNG bytes that
:mod:`server.reports.figures` writes deterministically. Core fonts carry Latin-1 only; text
outside it is replaced by ``?``.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime

from fpdf import FPDF
from fpdf.enums import XPos, YPos

FONT = "helvetica"
GREEN = (46, 125, 50)
ORANGE = (200, 90, 0)
GREY = (90, 90, 90)


def latin(text: object) -> str:
    """``text`` as the core fonts can print it."""
    return str(text).encode("latin-1", "replace").decode("latin-1")


def stamp(at: datetime | None) -> str:
    """A UTC time as ``2026-12-16 13:05:02 UTC``."""
    if at is None:
        return "-"
    return at.astimezone(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


class ReportPdf(FPDF):
    """A4 portrait, 15 mm margins, a footer with the title and the page number."""

    def __init__(self, title: str, created: datetime) -> None:
        super().__init__(orientation="portrait", unit="mm", format="A4")
        self.report_title = latin(title)
        self.set_margins(15, 15, 15)
        self.set_auto_page_break(True, margin=15)
        self.set_creation_date(created.astimezone(UTC))
        self.set_title(self.report_title)
        self.set_creator("Recupera-Reha service")
        self.set_producer("Recupera-Reha service (fpdf2)")
        self.set_compression(True)

    def footer(self) -> None:
        self.set_y(-12)
        self.set_font(FONT, size=7)
        self.set_text_color(*GREY)
        self.cell(0, 5, f"{self.report_title} - page {self.page_no()}/{{nb}}", align="C")
        self.set_text_color(0, 0, 0)

    def heading(self, text: str, size: float = 12) -> None:
        """A bold heading line."""
        self.set_font(FONT, "B", size)
        self.cell(0, size * 0.55, latin(text), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.set_font(FONT, size=9)

    def facts(self, rows: Sequence[tuple[str, str]], label_mm: float = 38) -> None:
        """Label / value lines; long values wrap."""
        for label, value in rows:
            self.set_font(FONT, "B", 9)
            self.cell(label_mm, 5, latin(label))
            self.set_font(FONT, size=9)
            self.multi_cell(0, 5, latin(value), align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT)

    def banner(self, text: str, color: tuple[int, int, int]) -> None:
        """A filled, white, bold line: the outcome at a glance."""
        self.set_fill_color(*color)
        self.set_text_color(255, 255, 255)
        self.set_font(FONT, "B", 11)
        self.multi_cell(
            0, 7, latin(text), fill=True, align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT
        )
        self.set_text_color(0, 0, 0)
        self.set_fill_color(255, 255, 255)  # tables fill their cells with the current colour
        self.set_font(FONT, size=9)

    def grid(
        self,
        header: Sequence[str],
        rows: Sequence[Sequence[str]],
        widths: Sequence[float],
        size: float = 8,
    ) -> None:
        """A table with a header row; ``widths`` in [mm]."""
        self.set_font(FONT, size=size)
        with self.table(
            col_widths=tuple(widths),
            width=sum(widths),
            align="LEFT",
            line_height=size * 0.5,
            text_align="LEFT",
            first_row_as_headings=True,
        ) as table:
            for values in (header, *rows):
                row = table.row()
                for value in values:
                    row.cell(latin(value))
        self.set_font(FONT, size=9)
