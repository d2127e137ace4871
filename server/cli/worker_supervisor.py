"""The worker process of ``exo up``: started, watched and restarted with backoff.

Each supervised process runs in its own process group: a terminal's Ctrl-C (SIGINT to the
foreground group) reaches ``exo up`` alone, which then stops its children in its order (the
hardware supervisor first) with SIGTERM, instead of every process, and the pools they run,
each handling the interrupt on its own, printing tracebacks and a restart notice on the way.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from server.settings import Settings

WORKER_STOP_TIMEOUT_S = 15.0
RESTART_BACKOFF_MIN_S = 0.5
RESTART_BACKOFF_MAX_S = 30.0
# A worker that ran this long before dying was healthy: the backoff starts over.
HEALTHY_RUN_S = 60.0


@dataclass(frozen=True)
class WorkerLiveness:
    """What ``/health`` reports about the supervised worker."""

    alive: bool
    restarts: int
    last_exit_code: int | None


class WorkerSupervisor:
    """Runs ``exo worker`` for ``settings`` and restarts it whenever it exits.

    Restarts wait ``RESTART_BACKOFF_MIN_S`` [s], doubling up to ``RESTART_BACKOFF_MAX_S``
    while the worker keeps dying quickly, so a crash loop does not spin the CPU.
    """

    def __init__(
        self,
        settings: Settings,
        *,
        module: str = "server.cli.worker",
        label: str = "worker",
        extra_args: tuple[str, ...] = (),
    ) -> None:
        # ``module``/``label``: another process supervised the same way (the 3D preview, the
        # hardware supervisor); ``extra_args`` go to it after ``--data-dir``.
        self._command = [
            sys.executable,
            "-m",
            module,
            "--data-dir",
            str(settings.data_dir),
            *extra_args,
        ]
        self._label = label
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._process: subprocess.Popen[bytes] | None = None
        self._restarts = 0
        self._last_exit_code: int | None = None
        self._thread = threading.Thread(target=self._watch, name=f"{label}-supervisor", daemon=True)

    def start(self) -> None:
        """Start the worker and its watcher thread; nothing once :meth:`stop` was called (a
        signal may stop ``exo up`` before it started its children)."""
        with self._lock:
            if self._stopping.is_set():
                return
            self._process = self._spawn()
        self._thread.start()

    def _spawn(self) -> subprocess.Popen[bytes]:
        return subprocess.Popen(self._command, process_group=0)  # module docstring

    def liveness(self) -> WorkerLiveness:
        """Whether the worker process runs now, and how often it was restarted."""
        with self._lock:
            alive = self._process is not None and self._process.poll() is None
            return WorkerLiveness(alive, self._restarts, self._last_exit_code)

    def _watch(self) -> None:
        backoff_s = RESTART_BACKOFF_MIN_S
        while True:
            with self._lock:
                process = self._process
            started = time.monotonic()
            code = process.wait()
            if self._stopping.is_set():
                return
            with self._lock:
                self._last_exit_code = code
            if time.monotonic() - started > HEALTHY_RUN_S:
                backoff_s = RESTART_BACKOFF_MIN_S
            print(
                f"exo up: the {self._label} exited with code {code}; "
                f"restarting it in {backoff_s:.1f} s",
                file=sys.stderr,
                flush=True,
            )
            if self._stopping.wait(backoff_s):
                return
            with self._lock:
                if self._stopping.is_set():
                    return
                self._process = self._spawn()
                self._restarts += 1
            backoff_s = min(2 * backoff_s, RESTART_BACKOFF_MAX_S)

    def stop(self) -> None:
        """Stop restarting; SIGTERM the worker (it hands its job back), SIGKILL if it hangs."""
        with self._lock:
            self._stopping.set()
            process = self._process
        if process is None:
            return
        process.terminate()
        try:
            process.wait(WORKER_STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
