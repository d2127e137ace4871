"""The heap kept for a solve (solver.native.heap): freed blocks reused without page faults,
nesting, up to KEPT_AFTER_BYTES kept for the next solve and the rest given back afterwards,
and both backends' solves inside it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from solved import problem, solved

from solver.native import heap
from solver.native.heap import heap_kept
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.fddp_backend import solve_fddp


def _huge_pages_always() -> bool:
    """The kernel backs anonymous memory with 2 MiB pages unasked: the counts below assume
    4 KiB pages (a fault a page), as on a kernel whose THP mode is madvise or never."""
    path = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    return path.exists() and "[always]" in path.read_text()


pytestmark = [
    pytest.mark.skipif(heap._LIBC is None, reason="the C library is not glibc"),
    pytest.mark.skipif(
        _huge_pages_always(), reason="transparent huge pages always on: faults are not per 4 KiB"
    ),
]

# What the heap does with a freed block depends on the process's history (a free top of
# the heap below the trim threshold serves the next block without a fresh mapping), so the
# fault counts are measured in a fresh interpreter, where that history is known: glibc's
# defaults and a small heap.
SCENARIO = """
import ctypes, json, resource, sys
from pathlib import Path
from solver.native import heap
from solver.native.heap import heap_kept

heap.KEPT_AFTER_BYTES = int(sys.argv[1])
BLOCK = 48 << 20  # above glibc's largest dynamic mmap threshold (32 MiB)
libc = heap._LIBC

def faults():  # minor faults of 4 malloc / write / free rounds of one block
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(4):
        block = libc.malloc(BLOCK)
        assert block
        ctypes.memset(block, 1, BLOCK)
        libc.free(block)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

def resident():
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096

out = {"outside": faults()}
with heap_kept():
    with heap_kept():
        pass
    out["depth_after_inner"] = heap._depth
    out["inside"] = faults()  # still kept after the inner one ended
    out["held"] = resident()
out["depth_after_outer"] = heap._depth
out["given_back"] = out["held"] - resident()
out["after"] = faults()
with heap_kept():
    out["next_solve"] = faults()  # what the first one left at the heap's top
print(json.dumps(out))
"""
BLOCK_BYTES = 48 << 20
PAGES = BLOCK_BYTES // 4096


def run_scenario(kept_after_bytes: int) -> dict[str, int]:
    done = subprocess.run(
        [sys.executable, "-c", SCENARIO, str(kept_after_bytes)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def scenario() -> dict[str, int]:
    """The module's own KEPT_AFTER_BYTES (768 MiB), above the block."""
    return run_scenario(heap.KEPT_AFTER_BYTES)


def test_a_freed_block_is_reused_inside_and_mapped_afresh_outside(scenario) -> None:
    assert scenario["outside"] >= 4 * PAGES * 0.9  # every round faults every page
    assert scenario["inside"] <= 1.5 * PAGES  # the first round only


def test_nested_uses_keep_the_heap_until_the_last_one_ends_and_the_next_solve_finds_it(
    scenario,
) -> None:
    assert scenario["depth_after_inner"] == 1 and scenario["depth_after_outer"] == 0
    # the freed block is below KEPT_AFTER_BYTES: it stays at the heap's top, resident
    assert scenario["given_back"] <= 0.1 * BLOCK_BYTES
    # the kept top serves a block outside a solve too, and the next solve: nothing mapped afresh
    assert scenario["after"] <= 0.1 * PAGES
    assert scenario["next_solve"] <= 0.1 * PAGES


def test_what_is_free_above_the_kept_bytes_is_given_back_as_the_solve_ends() -> None:
    kept = 16 << 20
    scenario = run_scenario(kept)
    assert scenario["inside"] <= 1.5 * PAGES
    # 48 MiB free at the top, 16 MiB kept: about 32 MiB back to the kernel at once
    assert scenario["given_back"] >= 0.8 * (BLOCK_BYTES - kept)
    assert scenario["given_back"] <= BLOCK_BYTES - 0.8 * kept
    # outside a solve the 16 MiB top cannot serve the block: glibc's mmap threshold is back
    assert scenario["after"] >= 4 * PAGES * 0.9
    # and the next solve maps afresh what was given back, not what was kept
    assert 0.5 * (PAGES - kept // 4096) <= scenario["next_solve"] <= 1.5 * PAGES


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
