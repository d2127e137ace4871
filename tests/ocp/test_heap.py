"""The heap kept for a solve (solver.native.heap): freed blocks reused without page faults,
nesting, memory given back afterwards, and both backends' solves inside it."""

from __future__ import annotations

import ctypes
import resource
from pathlib import Path

import pytest
from solved import problem, solved

from solver.native import heap
from solver.native.heap import heap_kept
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.fddp_backend import solve_fddp

pytestmark = pytest.mark.skipif(heap._LIBC is None, reason="the C library is not glibc")

# above glibc's largest dynamic mmap threshold (32 MiB): outside the context every such
# block is a fresh mapping, each of whose pages faults when first written
BLOCK_BYTES = 48 << 20
PAGES = BLOCK_BYTES // 4096
ROUNDS = 4


def _faults_of_blocks() -> int:
    """Minor page faults of ROUNDS malloc / write / free cycles of one BLOCK_BYTES block."""
    libc = heap._LIBC
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = (ctypes.c_size_t,)
    libc.free.argtypes = (ctypes.c_void_p,)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(ROUNDS):
        block = libc.malloc(BLOCK_BYTES)
        assert block
        ctypes.memset(block, 1, BLOCK_BYTES)
        libc.free(block)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


def _resident_bytes() -> int:
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096


def test_a_freed_block_is_reused_inside_and_mapped_afresh_outside() -> None:
    outside = _faults_of_blocks()
    with heap_kept():
        inside = _faults_of_blocks()
    assert outside >= ROUNDS * PAGES * 0.9  # every round faults every page
    assert inside <= 1.5 * PAGES  # the first round only


def test_nested_uses_keep_the_heap_until_the_last_one_ends_and_it_is_given_back() -> None:
    with heap_kept():
        with heap_kept():
            pass
        assert heap._depth == 1
        inner_done = _faults_of_blocks()  # still kept after the inner one ended
        held = _resident_bytes()
    assert heap._depth == 0
    assert inner_done <= 1.5 * PAGES
    # the freed block was in the heap; on the way out malloc_trim gave it back
    assert _resident_bytes() <= held - 0.8 * BLOCK_BYTES
    assert _faults_of_blocks() >= ROUNDS * PAGES * 0.9  # and the thresholds are back


def test_a_failing_body_restores_the_count() -> None:
    with pytest.raises(RuntimeError), heap_kept():
        raise RuntimeError("solver failed")
    assert heap._depth == 0


def test_both_backends_iterate_inside_it_and_leave_it() -> None:
    depths: dict[str, list[int]] = {"fddp": [], "casadi": []}
    solve_fddp(problem("sit"), on_iteration=lambda _: depths["fddp"].append(heap._depth))
    solve_casadi(
        problem("sit"),
        on_iteration=lambda _: depths["casadi"].append(heap._depth),
        warm=solved("sit"),
    )
    assert depths["fddp"] and set(depths["fddp"]) == {1}
    assert depths["casadi"] and set(depths["casadi"]) == {1}
    assert heap._depth == 0
