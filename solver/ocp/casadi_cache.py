"""On-disk cache of the CasADi stage functions and their derivatives.

Building the SX Jacobian and Hessian of a stage takes seconds to tens of seconds; they depend
only on the model, the contact configuration and the transcription constants, not on the
targets (those are parameters). The key hashes all of that plus the source of the modules
that build the expressions, so a code change never loads a stale function.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Callable
from pathlib import Path

import casadi as ca


def source_digest(*modules: object) -> str:
    """sha256 of the source text of modules (part of every cache key)."""
    digest = hashlib.sha256()
    for module in modules:
        digest.update(inspect.getsource(module).encode())  # type: ignore[arg-type]
    return digest.hexdigest()


class FunctionCache:
    """Loads a saved ``casadi.Function`` by key, or builds and saves it.

    directory: where functions are stored (created if missing); None disables the cache.
    """

    def __init__(self, directory: Path | None):
        self.directory = directory
        if directory is not None:
            directory.mkdir(parents=True, exist_ok=True)

    def get(self, key: str, build: Callable[[], ca.Function]) -> ca.Function:
        """The function stored under ``key``; built (and stored) on a miss."""
        if self.directory is None:
            return build()
        path = self.directory / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.casadi"
        if path.exists():
            return ca.Function.load(str(path))
        function = build()
        partial = path.with_suffix(".tmp")
        function.save(str(partial))
        partial.replace(path)
        return function
