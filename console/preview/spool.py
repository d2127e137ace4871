"""Hand-over between the API and the preview process through ``data_dir/preview/``.

The preview process writes ``address.json`` (its loopback port and pid) when it listens.
For each preview the API writes the trajectory and the wearer into ``scenes/<token>.scene``
(a JSON header line, then the trajectory file's bytes) and connects to the viser server at
``/scene/<token>``; the preview process takes the file (reads and deletes it) when that
client connects. Tokens are 192-bit random, files are private to the service's user, and a
file left over (a connection that never came) is swept after ``SCENE_TTL_S``.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from console.preview.errors import PreviewUnavailable, SceneNotFound

SCENE_TTL_S = 60.0
_TOKEN = re.compile(r"^[A-Za-z0-9_-]{32}$")


@dataclass(frozen=True)
class Address:
    """Where the preview process listens: loopback ``port``, and its ``pid``."""

    port: int
    pid: int


@dataclass(frozen=True)
class HandedScene:
    """What one preview shows: the trajectory file, the wearer and a title."""

    trajectory_file: bytes
    wearer: dict[str, float] | None
    title: str


def preview_dir(data_dir: Path) -> Path:
    """The hand-over folder, created private (0700) when missing."""
    folder = Path(data_dir) / "preview"
    (folder / "scenes").mkdir(parents=True, exist_ok=True, mode=0o700)
    return folder


def _write_private(path: Path, payload: bytes) -> None:
    """Write ``payload`` to ``path`` atomically (temporary file, then rename), mode 0600."""
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as file:
        file.write(payload)
    os.replace(tmp, path)


def write_address(data_dir: Path, port: int) -> None:
    """Publish the preview process's port (called by the preview process once it listens)."""
    payload = json.dumps({"port": port, "pid": os.getpid()}).encode()
    _write_private(preview_dir(data_dir) / "address.json", payload)


def remove_address(data_dir: Path) -> None:
    """Withdraw this process's address (it is stopping); a successor's stays."""
    try:
        if read_address(data_dir).pid == os.getpid():
            (preview_dir(data_dir) / "address.json").unlink(missing_ok=True)
    except PreviewUnavailable:
        return


def forget_address(data_dir: Path) -> None:
    """Remove an address left by a preview process that did not stop cleanly."""
    (Path(data_dir) / "preview" / "address.json").unlink(missing_ok=True)


def read_address(data_dir: Path) -> Address:
    """The preview process's address; PreviewUnavailable when none is published."""
    path = Path(data_dir) / "preview" / "address.json"
    try:
        values = json.loads(path.read_text())
        return Address(port=int(values["port"]), pid=int(values["pid"]))
    except FileNotFoundError as error:
        raise PreviewUnavailable("the preview process has not started (yet)") from error
    except (ValueError, KeyError, TypeError) as error:
        raise PreviewUnavailable(f"{path} is unreadable") from error


def _scene_path(data_dir: Path, token: str) -> Path:
    if not _TOKEN.match(token):
        raise SceneNotFound(token)
    return preview_dir(data_dir) / "scenes" / f"{token}.scene"


def hand_over(
    data_dir: Path, trajectory_file: bytes, wearer: dict[str, float] | None, title: str
) -> str:
    """Leave one scene for the preview process; returns its token."""
    token = secrets.token_urlsafe(24)
    header = json.dumps({"wearer": wearer, "title": title}).encode()
    _write_private(_scene_path(data_dir, token), header + b"\n" + trajectory_file)
    return token


def take(data_dir: Path, token: str) -> HandedScene:
    """Read and delete the scene of ``token``; SceneNotFound if absent or expired."""
    path = _scene_path(data_dir, token)
    try:
        payload = path.read_bytes()
        age_s = time.time() - path.stat().st_mtime
        path.unlink()
    except FileNotFoundError as error:
        raise SceneNotFound(token) from error
    if age_s > SCENE_TTL_S:
        raise SceneNotFound(token)
    header, _, trajectory_file = payload.partition(b"\n")
    values: dict[str, Any] = json.loads(header)
    return HandedScene(trajectory_file, values["wearer"], str(values["title"]))


def discard(data_dir: Path, token: str) -> None:
    """Remove the scene of ``token`` if the preview process never took it."""
    _scene_path(data_dir, token).unlink(missing_ok=True)


def sweep(data_dir: Path, older_than_s: float = SCENE_TTL_S) -> int:
    """Delete scenes older than ``older_than_s`` [s]; returns how many."""
    removed = 0
    for path in (preview_dir(data_dir) / "scenes").glob("*.scene"):
        try:
            if time.time() - path.stat().st_mtime > older_than_s:
                path.unlink()
                removed += 1
        except FileNotFoundError:
            continue  # taken meanwhile
    return removed


def pending(data_dir: Path) -> int:
    """Number of scenes handed over and not taken yet."""
    return sum(1 for _ in (preview_dir(data_dir) / "scenes").glob("*.scene"))
