"""Where generated and compiled solver code is kept between runs.

Compiled loop closures (``solver.hybrid``) and CasADi stage functions (``solver.ocp``) are
costly to build (seconds to tens of seconds) and depend only on the model geometry and the
code that generates them, which their cache keys hash. They live in a per-user cache folder,
outside the source tree, so that an installed package (e.g. the container image, where the
source tree is read-only) works as well as a clone.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

STALE_TEMPORARY_S = 3600.0  # a temporary file this old [s] is a writer's that died


def cache_dir(component: str) -> Path:
    """Cache folder of ``component``: ``$XDG_CACHE_HOME/recupera-exo/<component>``.

    ``XDG_CACHE_HOME`` defaults to ``~/.cache`` (XDG base directory specification). Callers
    that need another place pass their own folder explicitly.
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "recupera-exo" / component


def remove_stale_temporaries(directory: Path, pattern: str) -> None:
    """Delete the files of ``directory`` matching ``pattern`` (a writer's temporary names)
    older than STALE_TEMPORARY_S: what a writer killed between its write and its rename
    left. A file removed meanwhile by another process is skipped."""
    now_ns = time.time_ns()
    for path in directory.glob(pattern):
        with contextlib.suppress(OSError):
            if now_ns - path.stat().st_mtime_ns > STALE_TEMPORARY_S * 1e9:
                path.unlink()
