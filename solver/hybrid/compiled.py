"""C code generation of CasADi functions, compilation with gcc, and a ctypes caller.

The shared library is cached under a build directory, keyed by a hash of the generated C
source, the compiler, its flags and the CasADi version, verified against a sha256 sidecar before it
is loaded and rebuilt automatically when missing or corrupt, so a fresh clone works offline.
Calls go straight to the generated C entry points through ctypes with preallocated buffers:
no CasADi or numpy allocation per call.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from solver.hybrid.errors import CompilationError

CC_FLAGS = ("-O2", "-fPIC", "-shared")
SOURCE_NAME = "hybrid.c"


class CompiledFunction:
    """One generated C function with dense, preallocated input and output buffers.

    Buffers are named as the CasADi function names its inputs and outputs (for example
    ``inputs["y"]``, ``outputs["q"]``): fill inputs in place, call, read outputs (matrices
    are column-major: use `matrix`). Not thread-safe: each thread needs its own instance.
    """

    def __init__(self, library: ctypes.CDLL, function: ca.Function):
        self.name = function.name()
        self._entry = getattr(library, self.name)
        self._entry.restype = ctypes.c_int
        work = getattr(library, f"{self.name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work(*(ctypes.byref(s) for s in sizes))
        n_arg, n_res, n_iw, n_w = (int(s.value) for s in sizes)
        self.inputs = {
            function.name_in(i): np.zeros(function.nnz_in(i)) for i in range(function.n_in())
        }
        self.outputs = {
            function.name_out(i): np.zeros(function.nnz_out(i)) for i in range(function.n_out())
        }
        self._shapes = {function.name_out(i): function.size_out(i) for i in range(function.n_out())}
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        pointers = lambda arrays, n: (ctypes.c_void_p * max(n, 1))(  # noqa: E731
            *[a.ctypes.data for a in arrays], *([None] * (n - len(arrays)))
        )
        self._arg = pointers(list(self.inputs.values()), n_arg)
        self._res = pointers(list(self.outputs.values()), n_res)
        self._iw_p = self._iw.ctypes.data_as(ctypes.c_void_p)
        self._w_p = self._w.ctypes.data_as(ctypes.c_void_p)

    def __call__(self) -> None:
        """Evaluate with the current input buffers into the output buffers."""
        self._entry(self._arg, self._res, self._iw_p, self._w_p, 0)

    def matrix(self, name: str) -> np.ndarray:
        """Output ``name`` as a (rows x cols) array view."""
        rows, cols = self._shapes[name]
        return self.outputs[name].reshape((cols, rows)).T


def _sidecar(target: Path) -> Path:
    """The sha256 file next to a cached library."""
    return target.with_name(target.name + ".sha256")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _remove(target: Path) -> None:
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
        _remove(target)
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


def generate_source(functions: list[ca.Function]) -> str:
    """The C source CasADi generates for ``functions`` (one file, no header)."""
    generator = ca.CodeGenerator(SOURCE_NAME, {"with_header": False})
    for function in functions:
        generator.add(function)
    return generator.dump()


def library_key(source: str, compiler: str, flags: tuple[str, ...] = CC_FLAGS) -> str:
    """Cache key: sha256 of the generated C source, the compiler, its flags and CasADi.

    Any change to the geometry or to the code that generates the functions changes the
    source, so a stale library can never be picked up.
    """
    text = "\0".join([source, Path(compiler).name, *flags, ca.__version__])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _compiler() -> str:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise CompilationError("gcc", "no C compiler (gcc or cc) on PATH")
    return compiler


def compile_library(functions: list[ca.Function], build_dir: Path, extra_source: str = "") -> Path:
    """Path of the compiled library for ``functions``, generating and compiling it if missing.

    ``extra_source`` is C appended to the generated code (in the same translation unit, so
    that it calls the generated functions directly); it is part of the cache key.

    Keyed by `library_key`. A cached library is used only if its sha256 sidecar matches
    (`verified`). A new one is compiled in a scratch folder, fsynced, and renamed into place
    after its sidecar (both atomic), then the folder is fsynced: a crash or a concurrent
    builder never leaves a library that passes the check but is incomplete.
    """
    compiler = _compiler()
    source_text = generate_source(functions) + extra_source
    target = build_dir / f"libhybrid_{library_key(source_text, compiler)}.so"
    if verified(target):
        return target
    build_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=build_dir) as scratch:
        source = Path(scratch) / SOURCE_NAME
        source.write_text(source_text)
        partial = Path(scratch) / target.name
        command = [compiler, *CC_FLAGS, str(source), "-o", str(partial), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise CompilationError(" ".join(command), result.stderr)
        _write_durably(partial)
        sidecar = Path(scratch) / _sidecar(target).name
        _write_durably(sidecar, (_digest(partial) + "\n").encode())
        os.replace(sidecar, _sidecar(target))
        os.replace(partial, target)
        _fsync_directory(build_dir)
    return target


def load(path: Path, functions: list[ca.Function]) -> dict[str, CompiledFunction]:
    """Callers for ``functions`` from the compiled library at ``path``."""
    library = ctypes.CDLL(str(path))
    return {f.name(): CompiledFunction(library, f) for f in functions}


def load_or_rebuild(
    functions: list[ca.Function],
    build_dir: Path,
    extra_source: str = "",
    called: list[ca.Function] | None = None,
) -> tuple[Path, dict[str, CompiledFunction]]:
    """Compile if needed and load; a library the loader rejects is deleted and rebuilt once.

    Returns callers for ``called`` (default: all ``functions``). Raises CompilationError if
    the rebuilt library cannot be loaded either.
    """
    called = functions if called is None else called
    path = compile_library(functions, build_dir, extra_source)
    try:
        return path, load(path, called)
    except OSError:
        _remove(path)
    path = compile_library(functions, build_dir, extra_source)
    try:
        return path, load(path, called)
    except OSError as error:
        raise CompilationError(f"load {path}", str(error)) from error
