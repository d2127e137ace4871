"""glibc's heap kept for the length of a solve, and some of it for the next solve, so large
work arrays cost no page faults.

glibc serves an allocation above its mmap threshold (128 KiB at start, raised as mapped
blocks are freed, at most 32 MiB) with a fresh mapping, and gives the top of its heap back
to the kernel once more than its trim threshold is free. Every page of a fresh mapping or
of a re-grown heap is a page fault and a page the kernel zeroes. IPOPT's MUMPS allocates
its factor storage for every factorisation, above 32 MiB on the walk: 190,000 minor faults
and 0.47 s of system time per casadi walk, every solve. Crocoddyl's shooting data (about
1 MB a knot: about 320 MB for a walk's three levels) and its solvers, allocated per solve and
level, cost each fddp walk of a process about 126,000 faults and 0.3 s when the previous
solve had given its memory back (docs/ocp.md, "The heap during a solve", "The heap
between solves").

:func:`heap_kept` lifts both thresholds for the solve (1 GiB: freed memory is kept and
reused). Afterwards the mmap threshold goes to the value glibc's own adjustment ends at
(32 MiB), and the heap's free top is cut to at most ``KEPT_AFTER_BYTES`` (768 MiB), which
stay for the next solve: the trim threshold is set to that, and the top pad (what a trim
leaves) is raised to it for one trim, made at once, then set back to glibc's 128 KiB, so
neither the heap's growth nor the threads' arenas (whose heaps are at most 64 MiB, below
such a pad) keep more than before. Every solve after a process's first finds its memory
mapped. No ``malloc_trim``, which would also hand back the free pages inside the heap: they
stay too. So a process that has solved holds about its high-water mark, at most
``KEPT_AFTER_BYTES`` of it free at the top of the main arena: the worker's trade, about 1 GB
resident after a walk with both backends (docs/service.md, "A worker's memory"). Setting a
threshold switches glibc's dynamic adjustment off for the process, which the values
afterwards stand in for. Nested and concurrent uses share one count: the first in lifts,
the last out restores. Nothing happens where the C library is not glibc (no ``mallopt``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# mallopt's parameters (glibc's malloc.h)
M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3
KEPT_BYTES = 1 << 30  # both thresholds during a solve
# afterwards: the mmap threshold glibc's dynamic adjustment stops at on 64-bit
# (DEFAULT_MMAP_THRESHOLD_MAX), and the free heap top kept for the next solve (the trim
# threshold): a default walk's fddp solve touches about 490 MiB afresh (126,000 4 KiB pages)
AFTER_MMAP_THRESHOLD_BYTES = 32 << 20
KEPT_AFTER_BYTES = 768 << 20
GLIBC_TOP_PAD_BYTES = 128 << 10  # glibc's default top pad (mallopt(3))
_TRIM_PROBE_BYTES = 128 << 10  # above glibc's 64 KiB consolidation threshold, below mmap

_lock = threading.Lock()
_depth = 0


def _glibc() -> ctypes.CDLL | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
        libc.malloc.restype = ctypes.c_void_p
        libc.malloc.argtypes = (ctypes.c_size_t,)
        libc.free.argtypes = (ctypes.c_void_p,)
    except (OSError, AttributeError):
        return None
    return libc


_LIBC = _glibc()


def set_thresholds(mmap_bytes: int, trim_bytes: int, top_pad_bytes: int | None = None) -> bool:
    """glibc's mmap and trim thresholds and, if given, its top pad [bytes] (what a trim
    leaves at the heap's top, and what each growth adds); False if not glibc or refused."""
    if _LIBC is None:
        return False
    settings = [(M_MMAP_THRESHOLD, mmap_bytes), (M_TRIM_THRESHOLD, trim_bytes)]
    if top_pad_bytes is not None:
        settings.append((M_TOP_PAD, top_pad_bytes))
    return all([bool(_LIBC.mallopt(parameter, value)) for parameter, value in settings])


@contextmanager
def heap_kept() -> Iterator[None]:
    """Within: freed memory stays in the heap for the next allocation; afterwards up to
    ``KEPT_AFTER_BYTES`` of it for the next solve (see the module)."""
    global _depth
    with _lock:
        _depth += 1
        if _depth == 1:
            set_thresholds(KEPT_BYTES, KEPT_BYTES)
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and set_thresholds(
                AFTER_MMAP_THRESHOLD_BYTES, KEPT_AFTER_BYTES, KEPT_AFTER_BYTES
            ):
                _trim_top()
                _LIBC.mallopt(M_TOP_PAD, GLIBC_TOP_PAD_BYTES)


def _trim_top() -> None:
    """Give back what the main arena's top holds above the top pad now, not at some later
    free: glibc compares its top with the trim threshold whenever a freed chunk of at least
    64 KiB (FASTBIN_CONSOLIDATION_THRESHOLD, after merging with its free neighbours) goes
    back to the main arena, which this one does (the calling thread's arena: the main one
    for a solve on the main thread, as the worker's). Unlike ``malloc_trim``, the free
    blocks inside the heap keep their pages."""
    block = _LIBC.malloc(_TRIM_PROBE_BYTES)
    if block:
        _LIBC.free(block)
