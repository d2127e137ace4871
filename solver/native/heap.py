"""glibc's heap kept for the length of a solve, so its large work arrays cost no page faults.

glibc serves an allocation above its mmap threshold (128 KiB at start, raised as mapped
blocks are freed, at most 32 MiB) with a fresh mapping, and gives the top of its heap back
to the kernel once more than its trim threshold is free. Every page of a fresh mapping or
of a re-grown heap is a page fault and a page the kernel zeroes. IPOPT's MUMPS allocates
its factor storage for every factorisation, above 32 MiB on the walk: 190,000 minor faults
and 0.47 s of system time per casadi walk, every solve. Crocoddyl's shooting data and
solvers, allocated per solve and level, cost a fresh process's first fddp walks 130,000
faults and 0.35 s of system time, until the dynamic threshold has risen (docs/ocp.md,
"The heap during a solve").

:func:`heap_kept` lifts both thresholds for the solve (1 GiB: freed memory is kept and
reused) and afterwards sets them to the values glibc's own adjustment ends at (32 MiB,
64 MiB) and returns what is free to the kernel (``malloc_trim``), so the process does not
keep its high-water mark; afterwards, as under glibc's own adjustment, up to 64 MiB free at
the heap's top is kept for the next allocation. Setting a threshold switches glibc's
dynamic adjustment off for the process, which the values afterwards stand in for. Nested
and concurrent uses share one count: the first in lifts, the last out restores. Nothing
happens where the C library is not glibc (no ``mallopt``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# mallopt's parameters (glibc's malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
KEPT_BYTES = 1 << 30  # both thresholds during a solve
# afterwards: the mmap threshold glibc's dynamic adjustment stops at on 64-bit
# (DEFAULT_MMAP_THRESHOLD_MAX) and the trim threshold it then sets (twice that)
AFTER_MMAP_THRESHOLD_BYTES = 32 << 20
AFTER_TRIM_THRESHOLD_BYTES = 64 << 20

_lock = threading.Lock()
_depth = 0


def _glibc() -> ctypes.CDLL | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
        libc.malloc_trim.argtypes = (ctypes.c_size_t,)
    except (OSError, AttributeError):
        return None
    return libc


_LIBC = _glibc()


def set_thresholds(mmap_bytes: int, trim_bytes: int) -> bool:
    """glibc's mmap and trim thresholds [bytes]; False if not glibc or refused."""
    if _LIBC is None:
        return False
    return bool(_LIBC.mallopt(M_MMAP_THRESHOLD, mmap_bytes)) and bool(
        _LIBC.mallopt(M_TRIM_THRESHOLD, trim_bytes)
    )


@contextmanager
def heap_kept() -> Iterator[None]:
    """Within: freed memory stays in the heap for the next allocation (see the module)."""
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
                AFTER_MMAP_THRESHOLD_BYTES, AFTER_TRIM_THRESHOLD_BYTES
            ):
                _LIBC.malloc_trim(0)
