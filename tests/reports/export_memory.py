"""Peak memory of one export of one session, measured in a fresh process (run by
test_session_reports.py): ``python export_memory.py DATA_DIR SESSION_ID csv|mcap|pdf``
prints ``{"bytes": size of the export, "peak_growth_bytes": VmHWM - VmRSS before}``.

Everything is imported (matplotlib too, which the API loads with its first figure) and the
database opened before the baseline, so the growth is what the export itself holds at its
peak."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib.backends.backend_agg
import matplotlib.figure  # noqa: F401

from server.db.engine import make_engine
from server.db.sessions import Database
from server.models import TherapySession
from server.reports.csv_export import stream_csv
from server.reports.mcap_export import stream_mcap
from server.reports.session_facts import session_facts
from server.reports.session_pdf import load_report, render_session_report
from server.settings import Settings


def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise KeyError(field)


def main() -> None:
    data_dir, session_id, kind = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    db = Database(make_engine(Settings(data_dir=data_dir)))
    with db.session("read") as session:
        therapy = session.get(TherapySession, session_id)
        facts = session_facts(session, therapy)
        Path("/proc/self/clear_refs").write_text("5")  # reset VmHWM to the current RSS
        before = _status_kib("VmRSS")
        if kind == "csv":
            size = sum(len(piece) for piece in stream_csv(db, session_id))
        elif kind == "mcap":
            size = sum(len(piece) for piece in stream_mcap(db, facts))
        else:
            size = len(render_session_report(load_report(session, db, therapy)))
    growth = (_status_kib("VmHWM") - before) * 1024
    print(json.dumps({"bytes": size, "peak_growth_bytes": growth}))


if __name__ == "__main__":
    main()
