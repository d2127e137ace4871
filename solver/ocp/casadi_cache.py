"""On-disk cache of the CasADi stage functions and their derivatives.

Building the SX Jacobian and Hessian of a stage takes seconds to tens of seconds; they depend
only on the model, the contact configuration and the transcription constants, not on the
targets (those are parameters). The key hashes all of that plus the source of the modules
that build the expressions and of the whole ``solver.symbolic`` package, so a code change
never loads a stale function; a file that cannot be loaded is deleted and rebuilt.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import casadi as ca


def source_digest(*modules: object) -> str:
    """sha256 of the source text of modules (part of every cache key)."""
    digest = hashlib.sha256()
    for module in modules:
        digest.update(inspect.getsource(module).encode())  # type: ignore[arg-type]
    return digest.hexdigest()


def package_digest(package: ModuleType) -> str:
    """sha256 of every ``.py`` file of a package, by relative path (part of every cache key),
    so a change to any helper module (spatial algebra, joints, Cholesky) misses the cache."""
    root = Path(package.__file__).parent  # type: ignore[arg-type]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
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
            try:
                return ca.Function.load(str(path))
            except RuntimeError:  # unreadable or truncated file: casadi's load error
                path.unlink(missing_ok=True)
        function = build()
        # a temp name of our own in the same directory: concurrent writers never share one,
        # and the rename is atomic
        handle, partial = tempfile.mkstemp(prefix=path.stem, suffix=".tmp", dir=self.directory)
        os.close(handle)
        try:
            function.save(partial)
            os.replace(partial, path)
        finally:
            Path(partial).unlink(missing_ok=True)
        return function
