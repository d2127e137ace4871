"""The one local channel between the API and the supervisor process.

A Unix domain socket, ``supervisor.sock`` in ``data_dir``, created with mode 0600, so only
the service's own user reaches it (no port, no secret to leak). Each request is one
connection carrying one JSON line ``{"command": NAME, "args": {...}}``; the answer is one
JSON line ``{"ok": true, "result": ...}`` or ``{"ok": false, "error": {"code", "message"}}``.
The command ``subscribe`` instead answers a line every ``period_s`` [s] until the client
closes (telemetry). Commands and results are documented in docs/supervisor.md.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import os
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
SOCKET_NAME = "supervisor.sock"
MAX_LINE_BYTES = 1 << 20
MIN_PERIOD_S = 0.01
MAX_PATH_BYTES = 107  # sun_path holds 108 bytes with the terminating NUL (Linux)


def socket_path(data_dir: Path) -> Path:
    """Where the supervisor of ``data_dir`` listens."""
    return Path(data_dir) / SOCKET_NAME


class ChannelError(Exception):
    """Base class of the channel's errors."""


class SupervisorUnavailable(ChannelError):
    """No supervisor answers at ``path`` (not running, or it did not answer in time)."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path = path
        super().__init__(f"the hardware supervisor is not reachable at {path}: {reason}")


class CommandRefused(ChannelError):
    """The supervisor refused the command; ``code`` says why in one word."""

    def __init__(self, code: str, message: str, details: dict[str, Any] | None = None) -> None:
        self.code = code
        self.message = message
        self.details = details or {}
        super().__init__(f"{code}: {message}")


Handler = Callable[[str, dict[str, Any]], Any]
Telemetry = Callable[[], dict[str, Any]]


def _read_line(conn: socket.socket) -> bytes:
    chunks, size = [], 0
    while True:
        chunk = conn.recv(65536)
        if not chunk:
            break
        chunks.append(chunk)
        size += len(chunk)
        if chunk.endswith(b"\n") or size > MAX_LINE_BYTES:
            break
    return b"".join(chunks)


class ChannelServer:
    """Serves ``handler(command, args)`` and ``telemetry()`` on the socket, a thread each.

    ``handler`` returns a JSON-ready result or raises CommandRefused; any other exception is
    answered as ``internal_error`` and logged (the supervisor keeps serving).
    """

    def __init__(self, path: Path, handler: Handler, telemetry: Telemetry) -> None:
        self.path = Path(path)
        self._handler = handler
        self._telemetry = telemetry
        self._closed = threading.Event()
        if len(str(self.path).encode()) > MAX_PATH_BYTES:
            raise ChannelError(
                f"socket path {self.path} is longer than the {MAX_PATH_BYTES} bytes a Unix "
                "socket address holds: choose a shorter data_dir"
            )
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()  # a stale socket of a killed supervisor
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        old = os.umask(0o177)
        try:
            self._sock.bind(str(self.path))
        finally:
            os.umask(old)
        self._sock.listen(32)
        self._thread = threading.Thread(target=self._accept, name="channel", daemon=True)
        self._thread.start()

    def _accept(self) -> None:
        while not self._closed.is_set():
            try:
                conn, _ = self._sock.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        with conn:
            try:
                request = json.loads(_read_line(conn))
                command, args = str(request["command"]), dict(request.get("args") or {})
            except (ValueError, KeyError, TypeError) as error:
                self._send(conn, {"ok": False, "error": _error("bad_request", str(error))})
                return
            if command == "subscribe":
                self._stream(conn, float(args.get("period_s", 0.05)))
                return
            try:
                answer = {"ok": True, "result": self._handler(command, args)}
            except CommandRefused as refused:
                answer = {"ok": False, "error": _error(refused.code, refused.message)}
                answer["error"]["details"] = refused.details
            except Exception as error:  # the channel boundary: answer, log, keep serving
                log.exception("supervisor command %s failed", command)
                answer = {"ok": False, "error": _error("internal_error", repr(error))}
            self._send(conn, answer)

    def _stream(self, conn: socket.socket, period_s: float) -> None:
        period_s = max(period_s, MIN_PERIOD_S)
        while not self._closed.is_set():
            if not self._send(conn, {"ok": True, "result": self._telemetry()}):
                return
            time.sleep(period_s)

    @staticmethod
    def _send(conn: socket.socket, message: dict[str, Any]) -> bool:
        try:
            conn.sendall(json.dumps(message, allow_nan=False).encode() + b"\n")
        except OSError:
            return False
        return True

    def close(self) -> None:
        """Stop serving and remove the socket file."""
        self._closed.set()
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


def _request(command: str, args: dict[str, Any]) -> bytes:
    return json.dumps({"command": command, "args": args}).encode() + b"\n"


def _error(code: str, message: str) -> dict[str, Any]:
    return {"code": code, "message": message}


class ChannelClient:
    """The API's side: :meth:`call` a command, :meth:`subscribe` to telemetry."""

    def __init__(self, path: Path, timeout_s: float = 5.0) -> None:
        self.path = Path(path)
        self.timeout_s = timeout_s

    def _connect(self, timeout_s: float | None) -> socket.socket:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(timeout_s if timeout_s is not None else self.timeout_s)
        try:
            sock.connect(str(self.path))
        except OSError as error:
            sock.close()
            raise SupervisorUnavailable(self.path, error.strerror or str(error)) from error
        return sock

    def call(self, command: str, timeout_s: float | None = None, **args: Any) -> Any:
        """Send one command; its result, or CommandRefused / SupervisorUnavailable."""
        with self._connect(timeout_s) as sock:
            try:
                sock.sendall(_request(command, args))
                line = _read_line(sock)
            except OSError as error:
                raise SupervisorUnavailable(self.path, str(error)) from error
        return self._result(line)

    async def call_async(self, command: str, timeout_s: float | None = None, **args: Any) -> Any:
        """:meth:`call` on the event loop, without a thread: the stop routes use it, so that
        a stop waits on no free thread of the API's pool."""
        try:
            async with asyncio.timeout(timeout_s if timeout_s is not None else self.timeout_s):
                reader, writer = await asyncio.open_unix_connection(
                    str(self.path), limit=MAX_LINE_BYTES
                )
                try:
                    writer.write(_request(command, args))
                    await writer.drain()
                    line = await reader.readline()
                finally:
                    writer.close()
        except TimeoutError as error:
            raise SupervisorUnavailable(self.path, "no answer in time") from error
        except (OSError, ValueError) as error:  # ValueError: a line above MAX_LINE_BYTES
            raise SupervisorUnavailable(self.path, str(error)) from error
        return self._result(line)

    def _result(self, line: bytes) -> Any:
        if not line:
            raise SupervisorUnavailable(self.path, "closed without an answer")
        answer = json.loads(line)
        if not answer.get("ok"):
            error = answer.get("error") or {}
            raise CommandRefused(
                str(error.get("code", "refused")),
                str(error.get("message", "")),
                error.get("details") or {},
            )
        return answer.get("result")

    def subscribe(self, period_s: float = 0.05) -> Iterator[dict[str, Any]]:
        """Telemetry every ``period_s`` [s] until the caller stops iterating."""
        sock = self._connect(max(self.timeout_s, 10 * period_s))
        try:
            sock.sendall(_request("subscribe", {"period_s": period_s}))
            reader = sock.makefile("rb")
            for line in reader:
                yield json.loads(line)["result"]
        except OSError as error:
            raise SupervisorUnavailable(self.path, str(error)) from error
        finally:
            sock.close()
