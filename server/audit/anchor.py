"""The audit chain's head, anchored outside the database.

The hash chain shows a changed, inserted or removed row only while a later row follows it:
deleting the newest rows (or all of them) leaves a shorter chain that verifies. So after
every commit that appended entries, the newest ``(id, entry_hash)`` is written to
``audit_head.json`` in ``data_dir`` (atomically: a temporary file, fsync, rename, fsync of
the folder). Verification then requires that entry to be in the database, unchanged.

The head only moves forward (an ``flock`` serialises writers of one folder). A crash
between a commit and the head write leaves the head one commit behind, which verifies;
entries newer than the head (e.g. appended by another machine with its own data folder)
verify too, by the chain.
"""

from __future__ import annotations

import fcntl
import json
import os
from dataclasses import dataclass
from pathlib import Path

HEAD_FILE = "audit_head.json"


class AnchorUnreadable(Exception):
    """The head file exists but does not hold ``{"id": int, "entry_hash": str}``."""

    def __init__(self, path: Path, detail: str) -> None:
        super().__init__(f"audit head {path} is unreadable: {detail}")
        self.path = path
        self.detail = detail


@dataclass(frozen=True)
class ChainHead:
    """The newest audit entry known to have been committed."""

    id: int
    entry_hash: str


def head_path(data_dir: Path) -> Path:
    """Where the head of the audit chain of ``data_dir`` is kept."""
    return data_dir / HEAD_FILE


def read_head(path: Path) -> ChainHead | None:
    """The anchored head, or None when nothing was anchored yet."""
    try:
        raw = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    try:
        body = json.loads(raw)
        head = ChainHead(id=int(body["id"]), entry_hash=str(body["entry_hash"]))
    except (ValueError, KeyError, TypeError) as error:
        raise AnchorUnreadable(path, str(error)) from error
    return head


def advance_head(path: Path, head: ChainHead) -> None:
    """Anchor ``head`` unless a newer one is anchored already; durable on return."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        current = read_head(path)
        if current is not None and current.id >= head.id:
            return
        temporary = path.with_suffix(".tmp")
        with open(temporary, "w", encoding="utf-8") as out:
            json.dump({"id": head.id, "entry_hash": head.entry_hash}, out)
            out.flush()
            os.fsync(out.fileno())
        os.replace(temporary, path)
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)
