"""C code generation of CasADi functions, compilation with gcc, and a ctypes caller.

The shared library is built, cached and verified by ``native.library`` (keyed by a hash of
the generated C source, the compiler, its flags and the CasADi version; a sha256 sidecar
checked before loading; rebuilt automatically when missing or corrupt, so a fresh clone
works offline). Calls go straight to the generated C entry points through ctypes with
preallocated buffers: no CasADi or numpy allocation per call.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np

from solver.hybrid.errors import CompilationError
from solver.native import library
from solver.native.library import CC_FLAGS, verified

SOURCE_NAME = "hybrid.c"
__all__ = [
    "CC_FLAGS",
    "SOURCE_NAME",
    "CompiledFunction",
    "compile_source",
    "generate_source",
    "library_key",
    "load",
    "load_or_rebuild",
    "load_or_rebuild_source",
    "verified",
]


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
    return library.library_key(source, compiler, flags, (ca.__version__,))


def compile_source(source: str, build_dir: Path) -> Path:
    """Path of the library compiled from ``source`` (`generate_source`'s text and what is
    appended to it), compiled if missing. Cached, verified and written atomically by
    ``native.library.compile_library``, keyed by `library_key`."""
    return library.compile_library(
        source,
        build_dir,
        "libhybrid",
        extra_key=(ca.__version__,),
        source_name=SOURCE_NAME,
        error=CompilationError,
    )


def load(path: Path, functions: list[ca.Function]) -> dict[str, CompiledFunction]:
    """Callers for ``functions`` from the compiled library at ``path``."""
    shared = ctypes.CDLL(str(path))
    return {f.name(): CompiledFunction(shared, f) for f in functions}


def load_or_rebuild(
    functions: list[ca.Function],
    build_dir: Path,
    extra_source: str = "",
    called: list[ca.Function] | None = None,
) -> tuple[Path, dict[str, CompiledFunction]]:
    """Compile if needed and load; a library the loader rejects is deleted and rebuilt once.

    ``extra_source`` is C appended to the generated code (in the same translation unit, so
    that it calls the generated functions directly; part of the cache key, `library_key`).
    Returns callers for ``called`` (default: all ``functions``). Raises CompilationError if
    the rebuilt library cannot be loaded either.
    """
    called = functions if called is None else called
    return load_or_rebuild_source(generate_source(functions) + extra_source, build_dir, called)


def load_or_rebuild_source(
    source: str, build_dir: Path, called: list[ca.Function]
) -> tuple[Path, dict[str, CompiledFunction]]:
    """`load_or_rebuild` of an already generated ``source`` (`compile_source`'s)."""
    return library.load_or_rebuild(
        lambda: compile_source(source, build_dir),
        lambda path: load(path, called),
        error=CompilationError,
    )
