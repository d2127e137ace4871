"""Reading the service's reports and exports back with independent tools: poppler's
pdftotext / pdftoppm, the csv module, the ``mcap`` reader, ``can.LogReader``; and the
figures recomputed from the session logs as the API pages them."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
REPORTS_DIR = ROOT / "build" / "reports"


def require_poppler() -> None:
    """Fail with the install command when poppler's tools are missing (test.sh installs them)."""
    missing = [tool for tool in ("pdftotext", "pdftoppm") if shutil.which(tool) is None]
    assert not missing, f"{missing} missing: apt-get install -y poppler-utils (test.sh does)"


def pdf_text(pdf: bytes, tmp: Path) -> str:
    """The PDF's text as pdftotext lays it out."""
    require_poppler()
    path = tmp / "report.pdf"
    path.write_bytes(pdf)
    return subprocess.run(
        ["pdftotext", "-layout", str(path), "-"], check=True, capture_output=True, text=True
    ).stdout


def render_pages(pdf: bytes, out_stem: Path, dpi: int = 60) -> list[Path]:
    """Every page as PNG ``{out_stem}-N.png`` (pdftoppm)."""
    require_poppler()
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    source = out_stem.with_suffix(".pdf")
    source.write_bytes(pdf)
    subprocess.run(["pdftoppm", "-png", "-r", str(dpi), str(source), str(out_stem)], check=True)
    return sorted(out_stem.parent.glob(f"{out_stem.name}-*.png"))


def logs_of(
    client: httpx.Client, session_id: int
) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """(channels, time [s], reference, measured) of every batch, paged over GET /logs; the
    time on the session clock: one period per row, a batch starting where the previous one
    ended unless it starts later (docs/reports.md)."""
    times, reference, measured, channels, after, end = [], [], [], [], -1, -np.inf
    while True:
        page = client.get(
            f"/sessions/{session_id}/logs", params={"after_seq": after, "limit": 500}
        ).json()
        for batch in page["batches"]:
            channels = batch["channels"]
            n = len(batch["reference"])
            first = max(batch["t_start_s"], end)
            times.append(first + batch["period_s"] * np.arange(n))
            end = first + batch["period_s"] * n
            reference.append(np.array(batch["reference"]))
            measured.append(np.array(batch["measured"]))
        if page["next_after_seq"] is None:
            break
        after = page["next_after_seq"]
    return channels, np.concatenate(times), np.vstack(reference), np.vstack(measured)


def tracking_from_logs(
    client: httpx.Client, session_id: int
) -> dict[str, tuple[float, float, float]]:
    """Per actuator: RMS and max |measured - reference| position [m or rad] and when [s]."""
    channels, time_s, reference, measured = logs_of(client, session_id)
    result = {}
    for j, name in enumerate(channels):
        if not name.endswith(".position"):
            continue
        error = measured[:, j] - reference[:, j]
        k = int(np.abs(error).argmax())
        result[name.removesuffix(".position")] = (
            math.sqrt(float(np.mean(error**2))),
            float(abs(error[k])),
            float(time_s[k]),
        )
    return result
