"""Compiling C at run time into a cached, verified shared library, and loading it once.

Shared by the real-time cycle of the hybrid model (``solver.hybrid.compiled``: CasADi's
generated C, loaded with ctypes) and the CRC of the CAN layer (``hardware.canbus.crc8_c``:
a CPython extension module). A library is cached under a build directory, keyed by a hash
of its C source, the compiler, its flags and whatever else the caller names (the CasADi or
Python version), verified against a sha256 sidecar before it is loaded and rebuilt when
missing or corrupt, so a fresh clone works offline and a crash never leaves a library that
passes the check but is incomplete.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from solver.native.errors import CompilationError

CC_FLAGS = ("-O2", "-fPIC", "-shared")
Loaded = TypeVar("Loaded")


def _sidecar(target: Path) -> Path:
    """The sha256 file next to a cached library."""
    return target.with_name(target.name + ".sha256")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def remove(target: Path) -> None:
    """Delete a cached library and its sidecar (missing files are fine)."""
    for path in (target, _sidecar(target)):
        path.unlink(missing_ok=True)


def verified(target: Path) -> bool:
    """True if ``target`` exists and matches its sha256 sidecar; deletes a bad pair.

    A library without a sidecar, with a mismatching one (truncated or zero-length by a crash
    or a full disk) or unreadable is removed, so that the caller rebuilds it: loading a
    corrupt shared object can kill the process (SIGBUS in the dynamic loader).
    """
    if not target.exists():
        return False  # a concurrent builder may have written the sidecar but not the library
    try:
        good = _sidecar(target).read_text().strip() == _digest(target)
    except OSError:
        good = False
    if not good:
        remove(target)
    return good


def _write_durably(path: Path, data: bytes | None = None) -> None:
    """Write ``data`` to ``path`` (or keep its content) and fsync it."""
    with open(path, "wb" if data is not None else "rb+") as stream:
        if data is not None:
            stream.write(data)
        stream.flush()
        os.fsync(stream.fileno())


def _fsync_directory(directory: Path) -> None:
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def library_key(
    source: str, compiler: str, flags: Sequence[str] = CC_FLAGS, extra: Sequence[str] = ()
) -> str:
    """Cache key: sha256 of the C source, the compiler's name, its flags and ``extra``
    (versions of what the source is generated from or compiled against)."""
    text = "\0".join([source, Path(compiler).name, *flags, *extra])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def compiler(error: type[CompilationError] = CompilationError) -> str:
    """The C compiler on PATH (gcc, else cc); ``error`` if there is none."""
    found = shutil.which("gcc") or shutil.which("cc")
    if found is None:
        raise error("gcc", "no C compiler (gcc or cc) on PATH")
    return found


def compile_library(
    source_text: str,
    build_dir: Path,
    stem: str,
    flags: Sequence[str] = CC_FLAGS,
    extra_key: Sequence[str] = (),
    libraries: Sequence[str] = ("-lm",),
    source_name: str = "source.c",
    error: type[CompilationError] = CompilationError,
) -> Path:
    """Path of ``build_dir/<stem>_<key>.so`` compiled from ``source_text``, built if missing.

    Keyed by `library_key` (source, compiler, ``flags``, ``extra_key``). A cached library is
    used only if its sha256 sidecar matches (`verified`). A new one is compiled in a scratch
    folder, fsynced, and renamed into place after its sidecar (both atomic), then the folder
    is fsynced: a crash or a concurrent builder never leaves a library that passes the check
    but is incomplete. Raises ``error`` (a `CompilationError`) if gcc fails.
    """
    cc = compiler(error)
    target = build_dir / f"{stem}_{library_key(source_text, cc, flags, extra_key)}.so"
    if verified(target):
        return target
    build_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=build_dir) as scratch:
        source = Path(scratch) / source_name
        source.write_text(source_text)
        partial = Path(scratch) / target.name
        command = [cc, *flags, str(source), "-o", str(partial), *libraries]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise error(" ".join(command), result.stderr)
        _write_durably(partial)
        sidecar = Path(scratch) / _sidecar(target).name
        _write_durably(sidecar, (_digest(partial) + "\n").encode())
        os.replace(sidecar, _sidecar(target))
        os.replace(partial, target)
        _fsync_directory(build_dir)
    return target


def load_or_rebuild(
    build: Callable[[], Path],
    load: Callable[[Path], Loaded],
    rejected: tuple[type[Exception], ...] = (OSError,),
    error: type[CompilationError] = CompilationError,
) -> tuple[Path, Loaded]:
    """``build()`` (a `compile_library` call) then ``load(path)``; a library the loader
    rejects (one of ``rejected``: ctypes raises OSError, the import system ImportError) is
    deleted and rebuilt once. Raises ``error`` if the rebuilt one is rejected too."""
    path = build()
    try:
        return path, load(path)
    except rejected:
        remove(path)
    path = build()
    try:
        return path, load(path)
    except rejected as failure:
        raise error(f"load {path}", str(failure)) from failure
