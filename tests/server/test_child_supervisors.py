"""server.cli: the supervised children of exo up start nothing once stopped."""

from __future__ import annotations

from pathlib import Path

from server.cli.preview_supervisor import PreviewSupervisor
from server.settings import Settings


def test_no_preview_starts_once_the_service_stops(tmp_path: Path) -> None:
    """exo up stops its children at the signal while the API still answers requests; a
    preview asked for then must not start a process nobody would stop."""
    preview = PreviewSupervisor(Settings(data_dir=tmp_path))
    assert preview.liveness() is None
    preview.stop()
    preview.ensure_started()
    assert preview.liveness() is None  # no process, no watcher


def test_a_supervisor_stopped_before_it_started_starts_nothing(tmp_path: Path) -> None:
    """A signal can reach exo up between its handlers and its children's start."""
    from server.cli.worker_supervisor import WorkerSupervisor

    worker = WorkerSupervisor(Settings(data_dir=tmp_path))
    worker.stop()
    worker.start()
    liveness = worker.liveness()
    assert liveness.alive is False and liveness.restarts == 0
