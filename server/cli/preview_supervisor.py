"""The 3D preview process of ``exo up``: started with the first preview, then supervised.

It runs ``python -m console.preview`` through the worker's supervisor (restarted with
backoff while it keeps dying, SIGTERM on exit). It starts on demand, when the first browser
opens a preview, so a service nobody previews with does not carry its ~300 MB of models; and
``exo up`` keeps the worker as its only child until then.
"""

from __future__ import annotations

import threading

from console.preview import spool
from server.cli.worker_supervisor import WorkerLiveness, WorkerSupervisor
from server.settings import Settings


class PreviewSupervisor:
    """Starts the preview process once, on the first ``ensure_started``; stops it at exit."""

    def __init__(self, settings: Settings) -> None:
        self._supervisor = WorkerSupervisor(settings, module="console.preview", label="3D preview")
        self._lock = threading.Lock()
        self._started = False
        self._stopped = False  # exo up stops its children while the API still serves
        spool.forget_address(settings.data_dir)  # a predecessor's, if it was killed

    def ensure_started(self) -> None:
        """Start the preview process and its watcher unless they run already or the
        service is stopping (then the preview stays unavailable)."""
        with self._lock:
            if not self._started and not self._stopped:
                self._supervisor.start()
                self._started = True

    def liveness(self) -> WorkerLiveness | None:
        """What ``/health`` reports: None until the first preview started the process."""
        with self._lock:
            return self._supervisor.liveness() if self._started else None

    def stop(self) -> None:
        """Stop the preview process if it was started; none starts after this."""
        with self._lock:
            self._stopped = True
            if self._started:
                self._supervisor.stop()
