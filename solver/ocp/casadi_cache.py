"""On-disk cache of the CasADi stage functions and their derivatives, saved and compiled.

Building the SX Jacobian and Hessian of a stage takes seconds to tens of seconds; they depend
only on the model, the contact configuration and the transcription constants, not on the
targets (those are parameters). The key hashes all of that plus the source of the modules
that build the expressions and of the whole ``solver.symbolic`` package, so a code change
never loads a stale function; a file that cannot be loaded is deleted and rebuilt.

Two forms are kept under one key: the function itself (``<hash>.casadi``, CasADi's
serialisation, evaluated by CasADi's SX virtual machine) and, when the cache is asked for
compiled functions, its generated C compiled by gcc (``<hash>_<source hash>.so``, built,
verified against a sha256 sidecar and written atomically by :mod:`solver.native.library`),
loaded with ``casadi.external``. The compiled Jacobians and Hessians evaluate 3-4x faster
than the virtual machine at ``-O0`` and 6-7x at COMPILE_FLAGS (``-O1``), which gcc reaches
in about twice ``-O0``'s time on CasADi's source cut into small functions
(:mod:`solver.native.straight_line`; docs/ocp.md, "Compiled stage functions").

A cache made with ``defer_writes`` keeps the functions it builds in memory and writes them
only when :func:`write_pending` is called (by a worker once its job's result is stored,
:func:`solver.jobs.after_job`; at the interpreter's exit for anything left): serialising a
walk's twelve functions (about 160 MB) took 1.4-1.9 s of a 6 s cold build, time a therapist
waited for a motion that did not need the files. Until then the cache and every other cache
of this process find them in memory, so the actuator rounds and a second solve reuse them.
"""

from __future__ import annotations

import atexit
import hashlib
import inspect
import logging
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import casadi as ca

from solver.cache import remove_stale_temporaries
from solver.native import library, straight_line
from solver.native.errors import CompilationError

log = logging.getLogger(__name__)

# -O1 on the source cut into functions of 100 statements (straight_line.split_source): CasADi
# writes a stage Hessian as one straight-line function of 427k statements, on which gcc's
# optimising passes are superlinear (-O1: 102 s and 1.35 GB; -O0: 21 s); cut, -O1 takes
# 41-46 s and its code runs as fast as the whole function's at -O1, 1.9x -O0's (the walk's
# Hessian 0.68 against 1.29 ms, its Jacobian 0.26 against 0.53 ms; docs/ocp.md).
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")
# A large source with nothing cut in it (CasADi writing its functions in a form the cut does
# not admit) is compiled as before the cut: -O1 on a whole stage Hessian would take 102 s and
# 1.35 GB per gcc. Up to WHOLE_MAX_CHARS (about 8,000 statements) -O1 takes seconds whole.
UNCUT_FLAGS = ("-O0", "-fPIC", "-shared")
WHOLE_MAX_CHARS = 200_000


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


@dataclass(frozen=True)
class Request:
    """One function asked of the cache: its key, the name CasADi gives it (the C symbol of
    its compiled form) and how to build it on a miss."""

    key: str
    name: str
    build: Callable[[], ca.Function]


class FunctionCache:
    """Loads a saved ``casadi.Function`` by key, or builds and saves it.

    directory: where functions are stored (created if missing); None disables the cache.
    compiled: `many` returns the functions compiled to C, compiling them on a miss, from
    their second use on: a function built by this call (its first use: a new model, wearer
    or parameter set in its key) is returned as built, so a one-off problem does not pay
    gcc's 30 s of CPU per contact set on top of the build; first_use also compiles those.
    background: a second use returns the functions as CasADi evaluates them and compiles
    their libraries in this process's background thread (:func:`compile_in_background`),
    so the solve never waits for gcc; a later use loads them once built. Ignored without a
    directory.
    defer_writes: a built function is written to the directory by :func:`write_pending`, not
    at once (see the module docstring); meanwhile it is found in memory.
    """

    def __init__(
        self,
        directory: Path | None,
        compiled: bool = False,
        first_use: bool = False,
        background: bool = False,
        defer_writes: bool = False,
    ):
        self.directory = directory
        self.defer_writes = defer_writes
        self.compiled = compiled and directory is not None
        self.first_use = first_use
        self.background = background and not first_use
        self._built: set[str] = set()  # keys this cache built: their later rounds are a first use
        if directory is not None:
            directory.mkdir(parents=True, exist_ok=True)

    def _stem(self, key: str) -> str:
        return hashlib.sha256(key.encode()).hexdigest()[:32]

    def get(self, key: str, build: Callable[[], ca.Function]) -> ca.Function:
        """The function stored under ``key``; built (and stored) on a miss."""
        if self.directory is None:
            return build()
        path = self.directory / f"{self._stem(key)}.casadi"
        with _PENDING_LOCK:
            pending = _PENDING.get(path)
        if pending is not None:
            return pending
        if path.exists():
            try:
                return ca.Function.load(str(path))
            except RuntimeError:  # unreadable or truncated file: casadi's load error
                path.unlink(missing_ok=True)
        function = build()
        self._built.add(key)
        if self.defer_writes:
            with _PENDING_LOCK:
                _PENDING[path] = function
        else:
            _write(function, path)
        return function

    def many(self, requests: Sequence[Request]) -> list[ca.Function]:
        """The functions of ``requests`` in order: compiled if the cache is (from their second
        use, see the class), else as `get`.

        Missing libraries are generated one by one and compiled in parallel (one gcc per
        core), or, with ``background``, handed to the background thread while the functions
        are returned as CasADi evaluates them. A library that fails its sha256 check or that
        ``casadi.external`` cannot load is deleted and compiled again; CompilationError if
        gcc fails or the rebuilt library cannot be loaded either.
        """
        if not self.compiled:
            return [self.get(r.key, r.build) for r in requests]
        loaded: dict[int, ca.Function] = {}
        for i, request in enumerate(requests):
            function = self._load_compiled(request)
            if function is not None:
                loaded[i] = function
        missing, built = [], {}
        for i in (i for i in range(len(requests)) if i not in loaded):
            # saved by an earlier solve (not by this cache: a solve's later actuator rounds
            # would compile in the middle of it)
            saved = self._saved(requests[i].key) and requests[i].key not in self._built
            function = self.get(requests[i].key, requests[i].build)
            if (saved or self.first_use) and not self.background:
                missing.append(i)
                built[i] = function
            else:  # evaluated by CasADi this time (a first use, or compiling meanwhile)
                loaded[i] = function
                if saved and self.background:
                    self._compile_later(requests[i], function)
        sources = {i: generated_source(built[i]) for i in missing}
        workers = max(1, min(len(missing), os.cpu_count() or 1))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            compiled = pool.map(lambda i: self._compile(requests[i], sources[i]), missing)
            paths = dict(zip(missing, compiled, strict=True))
        for i in missing:
            try:
                loaded[i] = ca.external(requests[i].name, str(paths[i]))
            except RuntimeError as failure:
                library.remove(paths[i])
                raise CompilationError(f"load {paths[i]}", str(failure)) from failure
        return [loaded[i] for i in range(len(requests))]

    def _compile_later(self, request: Request, function: ca.Function) -> None:
        """Compile ``request``'s library in the background unless one is being compiled."""
        stem = self._stem(self._library_key(request))
        with _IN_FLIGHT_LOCK:
            if stem in _IN_FLIGHT and not _IN_FLIGHT[stem].done():
                return
            # the C source is generated here, in the caller's thread: CasADi's functions are
            # not shared with another thread; only gcc runs in the background
            source = generated_source(function)
            future = _background().submit(self._compile, request, source)
            future.add_done_callback(_report_failure)
            _IN_FLIGHT[stem] = future
        log.info("compiling %s in the background for later solves", request.name)

    def _saved(self, key: str) -> bool:
        """True if the function of ``key`` is saved, or waits in memory to be (it was built by
        an earlier call)."""
        assert self.directory is not None
        path = self.directory / f"{self._stem(key)}.casadi"
        with _PENDING_LOCK:
            if path in _PENDING:
                return True
        return path.exists()

    def _library_key(self, request: Request) -> str:
        """What the compiled library of ``request`` depends on beyond its generated source:
        the function's key (the code that builds it) and how it is compiled."""
        return request.key + "|" + _SOURCE_DIGEST + repr(COMPILE_FLAGS)

    def _load_compiled(self, request: Request) -> ca.Function | None:
        """The compiled library of ``request`` if one is cached, verified and loadable."""
        assert self.directory is not None
        stem = self._stem(self._library_key(request))
        for path in sorted(self.directory.glob(f"{stem}_*.so")):
            if not library.verified(path):  # deletes a library that fails its sidecar
                continue
            try:
                return ca.external(request.name, str(path))
            except RuntimeError:  # casadi could not load it: rebuild
                library.remove(path)
        return None

    def _compile(self, request: Request, source: str) -> Path:
        """gcc on ``source`` cut into small functions, at `compile_flags` (a warning if a large
        source had nothing to cut). The cut runs in the compiling thread (2.3 s of Python
        for a walk's Hessian, holding the GIL, which a solve spends in C)."""
        assert self.directory is not None
        split = straight_line.split_source(source)
        flags = compile_flags(split, len(source))
        if split.functions:
            log.info("%s: cut into %d pieces for gcc", request.name, split.pieces)
        elif flags == UNCUT_FLAGS:
            log.warning("%s: nothing could be cut, compiled at %s", request.name, flags[0])
        return library.compile_library(
            split.source,
            self.directory,
            self._stem(self._library_key(request)),
            flags=flags,
            extra_key=(ca.__version__,),
            source_name=f"{request.name}.c",
        )


def compile_flags(split: straight_line.Split, source_chars: int) -> tuple[str, ...]:
    """gcc's flags for a generated source of ``source_chars`` characters as ``split`` cut
    it: COMPILE_FLAGS if a function was cut or the source is small, else UNCUT_FLAGS."""
    if split.functions or source_chars <= WHOLE_MAX_CHARS:
        return COMPILE_FLAGS
    return UNCUT_FLAGS


def _write(function: ca.Function, path: Path) -> None:
    """Save ``function`` as ``path``: under a temp name of our own in the same directory
    (concurrent writers never share one), then renamed (atomic)."""
    handle, partial = tempfile.mkstemp(prefix=path.stem, suffix=".tmp", dir=path.parent)
    os.close(handle)
    try:
        function.save(partial)
        os.replace(partial, path)
    finally:
        Path(partial).unlink(missing_ok=True)


# path -> a function built by a cache with defer_writes, until write_pending saves it
_PENDING: dict[Path, ca.Function] = {}
_PENDING_LOCK = threading.Lock()


@dataclass(frozen=True)
class Written:
    """What :func:`write_pending` did: files written, their size [B] and the time [s]."""

    files: int
    size_b: int
    time_s: float


def write_pending() -> Written:
    """Write the functions that caches with ``defer_writes`` built to their files.

    Call it from the thread that built them (CasADi's objects are not shared between
    threads), once the result that waited on them is delivered. A function whose folder is
    gone (a temporary cache removed) is dropped; one that cannot be written (disk full,
    permissions) is logged and dropped: the cache only saves a later build, so nothing fails.
    """
    with _PENDING_LOCK:
        pending = list(_PENDING.items())
        _PENDING.clear()
    begin, files, size_b = time.perf_counter(), 0, 0
    folders = {folder for folder in {path.parent for path, _ in pending} if folder.is_dir()}
    for folder in folders:
        remove_stale_temporaries(folder, "*.tmp")  # a writer killed before its rename
    for path, function in pending:
        if path.parent not in folders:
            continue
        try:
            _write(function, path)
            size_b += path.stat().st_size
        except (OSError, RuntimeError) as error:  # RuntimeError: casadi's own write failure
            log.warning("could not save %s to the cache: %s", path.name, error)
            continue
        files += 1
    written = Written(files, size_b, time.perf_counter() - begin)
    if files:
        log.info(
            "saved %d cached functions (%.0f MB) in %.2f s", files, size_b / 1e6, written.time_s
        )
    return written


def pending_writes() -> int:
    """How many built functions wait for :func:`write_pending`."""
    with _PENDING_LOCK:
        return len(_PENDING)


atexit.register(write_pending)


_IN_FLIGHT: dict[str, Future[Path]] = {}  # library stem -> its background compile
_IN_FLIGHT_LOCK = threading.Lock()
_EXECUTOR: ThreadPoolExecutor | None = None


def _background() -> ThreadPoolExecutor:
    """The one thread that runs background compiles, one gcc at a time (a solve may be
    running on the other core); the interpreter waits for it at exit, so a compile that
    started is finished and its library written (atomically, by solver.native.library)."""
    global _EXECUTOR
    if _EXECUTOR is None:
        _EXECUTOR = ThreadPoolExecutor(max_workers=1, thread_name_prefix="casadi-compile")
    return _EXECUTOR


def _report_failure(future: Future[Path]) -> None:
    """A failed background compile is logged (the next second use compiles it again)."""
    if not future.cancelled() and future.exception() is not None:
        log.warning("background compile failed: %s", future.exception())


def compile_in_background() -> list[Future[Path]]:
    """The background compiles not finished yet (each a Future of its library's path)."""
    with _IN_FLIGHT_LOCK:
        return [future for future in _IN_FLIGHT.values() if not future.done()]


def wait_for_background_compiles(timeout_s: float | None = None) -> None:
    """Block until every background compile has ended (or ``timeout_s`` [s] passed); a
    compile that failed raises its CompilationError here."""
    with _IN_FLIGHT_LOCK:
        futures = list(_IN_FLIGHT.values())
    for future in futures:
        future.result(timeout=timeout_s)


def generated_source(function: ca.Function) -> str:
    """The C source CasADi generates for ``function`` (one file, no header)."""
    generator = ca.CodeGenerator(f"{function.name()}_source.c", {"with_header": False})
    generator.add(function)
    return generator.dump()


# this module's source and the cut's as imported (see casadi_stage.CODE_DIGEST)
_SOURCE_DIGEST = source_digest(sys.modules[__name__], straight_line)
