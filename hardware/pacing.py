"""The real-time pacing of a cyclic loop: sleep, then spin to the deadline.

One thread; each cycle sleeps until ``spin_s`` before its deadline and busy-waits only that
last part, so an idle loop does not take a core from the other processes of a 2-core
machine. Inside the context: SCHED_FIFO when the process may (root, or CAP_SYS_NICE), a
CPU wake-up latency request of 0 us on ``/dev/cpu_dma_latency`` where it may be written (as
``cyclictest`` does: the kernel's PM QoS then keeps idle cores out of their halt and sleep
states), the garbage collector paused (collected before and after), and an optional
``idle(until_s)`` hook that runs bounded work (e.g. writing the BLF recording) in the
sleeping part.

Why the latency request: on this KVM guest (cpuidle driver ``haltpoll``) a core that halts
in the sleep comes back cold, and the cycle after it costs more CPU: 1 kHz cycles of the 20
simulated drives took 563 us median and 1504 us p99 of thread CPU time with a 0.4 ms sleep
in between, 307 / 525 us with the request held (10,000 cycles each, quiet host), and the
paced loop missed 5.2 % against 0.45 % of its deadlines. An idle core then polls in the
kernel's idle loop instead of halting: any runnable task still runs at once (nothing is
starved), but the cores draw idle power as if busy while a loop runs; the request ends with
the context (the file closed), as the kernel's PM QoS interface defines.

A deadline is missed when a cycle's work ends after the next cycle's start; the loop then
restarts on the next future deadline instead of running a burst to catch up.
"""

from __future__ import annotations

import gc
import itertools
import os
import statistics
import struct
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass

IDLE_MIN_S = 0.0002  # the idle hook runs only when at least this much slack remains [s]
# busy-wait before each deadline [s]: covers the wake-up lateness of the sleep (measured
# under SCHED_FIFO on the shared 2-core machine at load 9: median 11 us, p99 29 us). A later
# wake-up only starts that cycle late; every microsecond spun is taken from the machine, and
# a SCHED_FIFO thread over 95 % of a core is throttled by the kernel (sched_rt_runtime_us)
SPIN_S = 0.0001
CPU_LATENCY_DEVICE = "/dev/cpu_dma_latency"  # the kernel's PM QoS CPU latency interface


@dataclass(frozen=True)
class PacingStats:
    """Figures of one paced run: achieved period median / p99 / max in [s], missed deadlines
    (count and share of cycles), cycles run, CPU share of the loop thread (0-1) and whether
    SCHED_FIFO was in force."""

    period_median_s: float
    period_p99_s: float
    period_max_s: float
    missed: int
    cycles: int
    missed_share: float
    cpu_share: float
    realtime: bool
    low_latency: bool = False


class CyclePacer:
    """Paces ``wait()`` calls to ``period_s``; use as a context manager around the loop."""

    def __init__(
        self,
        period_s: float,
        spin_s: float = SPIN_S,
        priority: int = 50,
        idle: Callable[[float], object] | None = None,
        latency_device: str | None = CPU_LATENCY_DEVICE,
    ) -> None:
        self.period_s = period_s
        self.spin_s = min(spin_s, period_s)
        self.priority = priority
        self.idle = idle
        self.realtime = False
        self.latency_device = latency_device
        self._latency_fd: int | None = None
        self._held_latency = False
        self.missed = 0
        self._starts = array("d")
        self._deadline = 0.0
        self._previous_policy: tuple[int, os.sched_param] | None = None

    def __enter__(self) -> CyclePacer:
        gc.collect()
        gc.disable()
        try:
            self._previous_policy = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.realtime = True
        except (PermissionError, AttributeError, OSError):
            self.realtime = False  # not permitted here: run at normal priority
        self._latency_fd = request_cpu_latency(self.latency_device)
        self._held_latency = self._latency_fd is not None
        self._cpu0, self._wall0 = time.thread_time(), time.perf_counter()
        self._deadline = self._wall0
        return self

    def __exit__(self, *exc: object) -> None:
        self._cpu, self._wall = time.thread_time(), time.perf_counter()
        try:
            if self.realtime and self._previous_policy is not None:
                policy, param = self._previous_policy
                os.sched_setscheduler(0, policy, param)
        finally:
            if self._latency_fd is not None:
                os.close(self._latency_fd)  # closing the file ends the request
                self._latency_fd = None
            gc.enable()
            gc.collect()

    @property
    def low_latency(self) -> bool:
        """Whether this run holds the 0 us CPU latency request (known once entered)."""
        return self._held_latency

    def wait(self) -> float:
        """Block until the next cycle start; returns it (``time.perf_counter`` seconds)."""
        now = time.perf_counter()
        deadline = self._deadline
        if now > deadline and self._starts:
            late = int((now - deadline) / self.period_s) + 1
            self.missed += late
            deadline += late * self.period_s
        spin_from = deadline - self.spin_s
        if self.idle is not None and spin_from - now > IDLE_MIN_S:
            self.idle(spin_from)
            now = time.perf_counter()
        if spin_from > now:
            time.sleep(spin_from - now)
        while (start := time.perf_counter()) < deadline:
            pass
        self._starts.append(start)
        self._deadline = deadline + self.period_s
        return start

    def stats(self) -> PacingStats:
        """Figures of the run so far (call after the context exits for the CPU share)."""
        starts = self._starts
        periods = sorted(b - a for a, b in itertools.pairwise(starts)) or [0.0]
        cycles = len(starts)
        wall = getattr(self, "_wall", time.perf_counter()) - self._wall0
        cpu = getattr(self, "_cpu", time.thread_time()) - self._cpu0
        return PacingStats(
            period_median_s=statistics.median(periods),
            period_p99_s=periods[min(len(periods) - 1, int(0.99 * len(periods)))],
            period_max_s=periods[-1],
            missed=self.missed,
            cycles=cycles,
            missed_share=self.missed / max(cycles + self.missed, 1),
            cpu_share=cpu / wall if wall > 0 else 0.0,
            realtime=self.realtime,
            low_latency=self.low_latency,
        )


def request_cpu_latency(device: str | None = CPU_LATENCY_DEVICE) -> int | None:
    """Ask the kernel for a 0 us CPU wake-up latency for as long as the returned file
    descriptor stays open (close it to end the request); None where the device is absent or
    not writable (not root: the loop runs without it)."""
    if device is None:
        return None
    try:
        fd = os.open(device, os.O_WRONLY)
    except OSError:
        return None
    try:
        os.write(fd, struct.pack("i", 0))  # a 32-bit latency in us, native byte order
    except OSError:
        os.close(fd)
        return None
    return fd
