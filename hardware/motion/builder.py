"""Set-point tables built in a process of their own, so the loop keeps its interpreter.

Building a table resamples the trajectory and resolves the hybrid model at every row: a
second or more of Python and NumPy for a walk. In the supervisor's process that would hold
the GIL while the loop holds the patient after a motion (arming the next motion from
``holding``), and the loop would start its cycles tens of ms late (seen: 47 ms, a
``loop_deadline`` stop). :class:`SetpointBuilder` runs :func:`build_table` in one spawned
worker process instead; the loop's process only unpickles the result (a few ms for a walk).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from functools import cache
from typing import Any

from hardware.motion.setpoints import SetpointError, SetpointTable, build_setpoints
from solver.jobs import parse_wearer
from solver.model import ExoModel, build_model
from solver.trajectory import from_bytes

BUILD_TIMEOUT_S = 120.0  # a long walk on a loaded machine; arming waits this long at most
# The builder is batch work beside the loop: it must not inherit the supervisor's raised
# priority (nice -10), or it competes with the loop's other threads for the CPU.
BUILDER_NICE = 5
PR_SET_PDEATHSIG = 1  # linux/prctl.h


@cache
def _model(wearer: tuple[tuple[str, float], ...] | None) -> ExoModel:
    return build_model(parse_wearer(dict(wearer) if wearer is not None else None))


def build_table(
    wearer: dict[str, float] | None, trajectory_file: bytes, rate_hz: float
) -> SetpointTable:
    """The set-point table at ``rate_hz`` [Hz] of a stored trajectory for a wearer (the
    model is built once per wearer in the builder process)."""
    key = tuple(sorted(wearer.items())) if wearer is not None else None
    return build_setpoints(_model(key), from_bytes(trajectory_file), rate_hz)


def _start_builder(supervisor_pid: int) -> None:
    """In the builder process: below the supervisor's priority, and ended with it."""
    os.setpriority(os.PRIO_PROCESS, 0, BUILDER_NICE)
    if sys.platform == "linux":  # a supervisor killed with SIGKILL leaves no builder behind
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != supervisor_pid:  # it died before the line above took effect
        os._exit(0)


def _warm_up() -> None:
    """Import the solver and build the default model: the first arming is not the slow one."""
    _model(None)


class SetpointBuilder:
    """One spawned worker process building tables; :meth:`close` ends it."""

    def __init__(self) -> None:
        self._pool = self._new_pool()

    @staticmethod
    def _new_pool() -> ProcessPoolExecutor:
        # spawn, not fork: the supervisor has threads (loop, channel, recorder) when it forks
        pool = ProcessPoolExecutor(
            1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_builder,
            initargs=(os.getpid(),),
        )
        pool.submit(_warm_up)
        return pool

    def build(
        self,
        wearer: dict[str, Any] | None,
        trajectory_file: bytes,
        rate_hz: float,
        timeout_s: float = BUILD_TIMEOUT_S,
    ) -> SetpointTable:
        """The table of ``trajectory_file``; SetpointError when it cannot be built (the
        builder's refusal, a timeout after ``timeout_s`` [s], or a dead builder process)."""
        future = self._pool.submit(build_table, wearer, trajectory_file, rate_hz)
        try:
            return future.result(timeout_s)
        except FutureTimeout as error:
            self._restart()
            raise SetpointError(f"building the set-points took over {timeout_s:g} s") from error
        except BrokenProcessPool as error:
            self._restart()
            raise SetpointError(f"the set-point builder process died ({error})") from error

    def _restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def close(self, wait: bool = True) -> None:
        """End the builder process: at once with ``wait`` False (a build under way runs out
        in the background; the builder ends with the supervisor process anyway)."""
        self._pool.shutdown(wait=wait, cancel_futures=True)
