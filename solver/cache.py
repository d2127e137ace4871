"""Where generated and compiled solver code is kept between runs.

Compiled loop closures (``solver.hybrid``) and CasADi stage functions (``solver.ocp``) are
costly to build (seconds to tens of seconds) and depend only on the model geometry and the
code that generates them, which their cache keys hash. They live in a per-user cache folder,
outside the source tree, so that an installed package (e.g. the container image, where the
source tree is read-only) works as well as a clone.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(component: str) -> Path:
    """Cache folder of ``component``: ``$XDG_CACHE_HOME/recupera-exo/<component>``.

    ``XDG_CACHE_HOME`` defaults to ``~/.cache`` (XDG base directory specification). Callers
    that need another place pass their own folder explicitly.
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "recupera-exo" / component
