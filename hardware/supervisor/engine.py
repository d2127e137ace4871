"""One control cycle of the supervisor, every check included; no threads, no sleeping.

``Engine.cycle(now_s)`` is what the real-time thread calls once per period (and what tests
call with a clock of their own, so every safety reaction is tested cycle by cycle):

1. commands queued by other threads (start, stop, emergency stop) take effect;
2. the reference advances (``Playback``: the set-point table, or the ramp of a stop);
3. command limits again (Table I range and speed), then SYNC + commands go out;
4. the simulated robot, if any, has its turn; the status comes in and is checked frame by
   frame (``CyclicExchange``); rejected frames are extrapolated within the loss budget;
5. tracking error, console heartbeat, loop deadline, watchdog checkpoints;
6. the lifecycle moves (completed, standstill reached, fault) and the row is recorded.

A fault while a motion runs starts the controlled stop its class calls for
(``faults.REACTIONS``); a category 0 fault quick-stops every drive and ends the loop after
``stop_cycles`` more cycles. Nothing restarts by itself.
"""

from __future__ import annotations

import queue
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hardware.canbus.cyclic import CyclicExchange
from hardware.errors import LinkFault
from hardware.supervisor.faults import REACTIONS, Fault, FaultClass
from hardware.supervisor.lifecycle import Event, Lifecycle, State
from hardware.supervisor.link_faults import REJECTED, fault_class, is_integrity
from hardware.supervisor.playback import Playback
from hardware.supervisor.recording import SampleRecorder
from hardware.supervisor.settings import SupervisorSettings
from hardware.supervisor.watchdog import RECEIVED, SENT, Watchdog
from solver.model import actuators

MOVING = (State.ACTIVE, State.STOPPING)


@dataclass(frozen=True)
class Command:
    """A request for the loop: ``kind`` in start / stop / install; ``code`` the stop's fault
    class; ``payload`` for install: (table, recorder, BLF recorder, done event)."""

    kind: str
    code: FaultClass | None = None
    actor: str | None = None
    at_s: float = 0.0
    payload: Any = None


class Engine:
    """The per-cycle state of a running loop over one exchange and one set-point table.

    ``poll(now_s)`` gives the simulated robot its turn and ``plant(playback)`` sets its load
    for the commanded pose (both None on hardware); ``emit(event)``
    receives every transition and fault as a dict (called in the loop thread: it must only
    enqueue). ``lifecycle`` is shared with the supervisor, which moves it only while the loop
    is not running.
    """

    def __init__(
        self,
        exchange: CyclicExchange,
        playback: Playback,
        lifecycle: Lifecycle,
        settings: SupervisorSettings,
        emit: Callable[[dict[str, Any]], None],
        poll: Callable[[float], None] | None = None,
        watchdog: Watchdog | None = None,
        plant: Callable[[Playback], None] | None = None,
    ) -> None:
        self.exchange = exchange
        self.playback = playback
        self.lifecycle = lifecycle
        self.settings = settings
        self.emit = emit
        self.poll = poll
        self.watchdog = watchdog
        self.plant = plant
        self.commands: queue.SimpleQueue[Command] = queue.SimpleQueue()
        self.recorder: SampleRecorder | None = None
        self.session_id: int | None = None
        specs = actuators()
        self.names = tuple(s.name for s in specs)
        self._lower = np.array([s.lower for s in specs])
        self._upper = np.array([s.upper for s in specs])
        self._speed = np.array([s.max_velocity for s in specs])
        linear = np.array([s.kind == "linear" for s in specs])
        self._tolerance = np.where(
            linear, settings.tracking_tolerance_m, settings.tracking_tolerance_rad
        )
        self.period_s = 1.0 / playback.table.rate_hz
        n = len(self.names)
        self.measured_position = np.array(exchange.status.position, dtype=float)
        self.measured_velocity = np.zeros(n)
        self.measured_force = np.zeros(n)
        self.sent_position = playback.position.copy()
        self._last_valid_s = np.zeros(n)
        self._loss_reported = np.zeros(n, dtype=bool)
        self._integrity = np.zeros(n, dtype=bool)
        self.rejected = 0
        self.extrapolated = 0
        self.faults: list[Fault] = []
        self._recorded: set[tuple[FaultClass, str | None]] = set()
        self.console_deadline_s = float("inf")
        self.running = True
        self._stop_cycles_left = -1
        self._cycle_start_s: float | None = None
        self.stop_requested_at_s: float | None = None
        self.stop_applied_at_s: float | None = None
        self.last_stop: tuple[float, float] | None = None  # (requested, first frames sent) [s]
        self.cycles = 0
        self.started = False

    # -- commands (from any thread) -----------------------------------------------------
    def request(self, command: Command) -> None:
        """Queue a command for the next cycle."""
        self.commands.put(command)

    def _apply_commands(self, now_s: float) -> None:
        while True:
            try:
                command = self.commands.get_nowait()
            except queue.Empty:
                return
            if command.kind == "start" and self.lifecycle.state is State.ARMED:
                self.lifecycle.fire(Event.START)
                self.playback.start()
                self.started = True
                self._event("start", now_s, actor=command.actor)
            elif command.kind == "install" and self.lifecycle.state is State.HOLDING:
                table, recorder, blf, done = command.payload
                self.playback = Playback(table)
                self.recorder, self.exchange.recorder = recorder, blf
                self.session_id = recorder.session_id
                self.started, self.stop_requested_at_s, self.stop_applied_at_s = False, None, None
                self._stop_cycles_left = -1
                done.set()
            elif command.kind == "stop" and command.code is not None:
                # this cycle's frames are the first ones sent after the stop request
                self.last_stop = (command.at_s, now_s)
                if self.stop_requested_at_s is None:
                    self.stop_requested_at_s = command.at_s
                self._stop(command.code, f"{command.code.value} by {command.actor}", now_s, None)

    # -- faults -------------------------------------------------------------------------
    def _event(self, kind: str, now_s: float, **details: Any) -> None:
        self.emit(
            {
                "kind": kind,
                "at_s": now_s,
                "state": self.lifecycle.state.value,
                "session_id": self.session_id,
                "started": self.started,  # the motion had started (a stop before ends nothing)
                **details,
            }
        )

    def fault(self, code: FaultClass, message: str, now_s: float, actuator: str | None = None):
        """Record a fault and react as its class says (called from the loop only).

        A fault of the same class and actuator is recorded once per episode (until the
        faults are acknowledged): a flag a drive raises every cycle is one fault, not 1000 a
        second; the reaction applies every time.
        """
        key = (code, actuator)
        if key not in self._recorded:
            self._recorded.add(key)
            self.faults.append(Fault(code, actuator, message, now_s))
            self._event("fault", now_s, code=code.value, actuator=actuator, message=message)
        self._stop(code, message, now_s, actuator)

    def clear_faults(self) -> None:
        """The faults were acknowledged: forget them (a new episode records them again)."""
        self.faults.clear()
        self._recorded.clear()

    def _stop(self, code: FaultClass, message: str, now_s: float, actuator: str | None) -> None:
        reaction = REACTIONS[code]
        state = self.lifecycle.state
        if reaction.category == 0:
            if state is not State.FAULT:
                self.lifecycle.fire(Event.FAULT)
                self.exchange.quick_stop()
                self.playback.ramp_down(0.0)
                self._stop_cycles_left = self.settings.stop_cycles
                self._event("fault_stop", now_s, category=0, reason=message)
            return
        if state is State.ACTIVE:
            self.lifecycle.fire(Event.STOP)
            self._event("stopping", now_s, category=reaction.category, reason=message)
        if state in MOVING:
            self.playback.ramp_down(reaction.ramp_s)
            if self.stop_applied_at_s is None:
                self.stop_applied_at_s = now_s

    # -- the cycle ----------------------------------------------------------------------
    def cycle(self, now_s: float) -> None:
        """Run one control cycle at time ``now_s`` [s] (see the module docstring)."""
        self._check_deadline(now_s)
        self._apply_commands(now_s)
        playback = self.playback
        playback.advance()
        position = playback.position
        if self.lifecycle.state is not State.FAULT:
            self._check_command(position, now_s)
        np.clip(position, self._lower, self._upper, out=position)
        self.exchange.send(position, playback.force, now_s)
        if self.watchdog is not None:
            self.watchdog.kick(SENT)
        if self.plant is not None:
            self.plant(playback)
        if self.poll is not None:
            self.poll(now_s)
        self._read_status(self.exchange.receive(now_s), now_s)
        if self.watchdog is not None:
            self.watchdog.kick(RECEIVED)
        self._check_tracking(position, now_s)
        self._check_console(now_s)
        self._advance_lifecycle(now_s)
        if self.recorder is not None and self.lifecycle.state in MOVING:
            self.recorder.record(
                playback.s / playback.table.rate_hz,
                (position, playback.velocity, playback.force),
                (self.measured_position, self.measured_velocity, self.measured_force),
            )
        self.sent_position[:] = position
        self.cycles += 1

    def _check_deadline(self, now_s: float) -> None:
        previous, self._cycle_start_s = self._cycle_start_s, now_s
        if previous is None:
            return
        late_s = now_s - previous - self.period_s
        if late_s > self.settings.deadline_budget_s:
            self.fault(
                FaultClass.LOOP_DEADLINE,
                f"cycle started {late_s * 1e3:.1f} ms late "
                f"(budget {self.settings.deadline_budget_s * 1e3:.0f} ms)",
                now_s,
            )

    def _check_command(self, position: np.ndarray, now_s: float) -> None:
        outside = (position < self._lower) | (position > self._upper)
        speed = np.abs(position - self.sent_position) / self.period_s
        fast = speed > self._speed * 1.05
        if self.cycles and (outside.any() or fast.any()):
            i = int(np.flatnonzero(outside | fast)[0])
            what = "outside its range" if outside[i] else f"at {speed[i]:.3g}/s over its speed"
            self.fault(
                FaultClass.COMMAND_LIMIT,
                f"set-point {position[i]:.5g} of {self.names[i]} {what} (Table I)",
                now_s,
                self.names[i],
            )

    def _read_status(self, link: list[LinkFault], now_s: float) -> None:
        status = self.exchange.status
        received = status.received
        integrity = self._integrity
        for fault in link:
            if isinstance(fault, REJECTED):
                self.rejected += 1
                if fault.drive is not None and is_integrity(fault):
                    integrity[self.names.index(fault.drive)] = True
                continue
            code = fault_class(fault)
            if code is not None:
                drive = getattr(fault, "drive", None)
                self.fault(code, str(fault), now_s, drive)
        for i in range(len(received)):
            if received[i]:
                self.measured_position[i] = status.position[i]
                self.measured_velocity[i] = status.velocity[i]
                self.measured_force[i] = status.force[i]
                self._last_valid_s[i] = now_s
                self._loss_reported[i] = False
                integrity[i] = False
            else:  # extrapolated from the last valid status, within the loss budget
                self.extrapolated += 1
                self.measured_position[i] += self.measured_velocity[i] * self.period_s
                if not self._last_valid_s[i]:
                    self._last_valid_s[i] = now_s
                silent_s = now_s - self._last_valid_s[i]
                if silent_s >= self.settings.loss_budget_s and not self._loss_reported[i]:
                    self._loss_reported[i] = True
                    code = (
                        FaultClass.FRAME_INTEGRITY
                        if integrity[i]
                        else FaultClass.COMMUNICATION_LOSS
                    )
                    self.fault(
                        code,
                        f"no valid status from {self.names[i]} for {silent_s * 1e3:.1f} ms "
                        f"(budget {self.settings.loss_budget_s * 1e3:.0f} ms)",
                        now_s,
                        self.names[i],
                    )

    def _check_tracking(self, position: np.ndarray, now_s: float) -> None:
        if self.lifecycle.state is State.FAULT:
            return
        error = np.abs(self.measured_position - self.sent_position)
        over = error > self._tolerance
        if over.any():
            i = int(np.flatnonzero(over)[0])
            self.fault(
                FaultClass.TRACKING_ERROR,
                f"{self.names[i]} is {error[i]:.4g} from its reference "
                f"(tolerance {self._tolerance[i]:g})",
                now_s,
                self.names[i],
            )

    def _check_console(self, now_s: float) -> None:
        if self.lifecycle.state is State.ACTIVE and now_s > self.console_deadline_s:
            self.console_deadline_s = float("inf")
            self.fault(
                FaultClass.CONSOLE_HEARTBEAT_LOST,
                f"the console's liveness token was not renewed within "
                f"{self.settings.console_timeout_s:g} s",
                now_s,
            )

    def _advance_lifecycle(self, now_s: float) -> None:
        state, playback = self.lifecycle.state, self.playback
        if state is State.ACTIVE and playback.finished:
            self.lifecycle.fire(Event.COMPLETE)
            self._flush()
            self._event("complete", now_s)
        elif state is State.STOPPING and playback.standstill:
            if self._stop_cycles_left < 0:
                self._stop_cycles_left = self.settings.stop_cycles
            self._stop_cycles_left -= 1
            if self._stop_cycles_left <= 0:
                self.lifecycle.fire(Event.STANDSTILL)
                self._flush()
                self._event("standstill", now_s)
        elif state is State.FAULT:
            self._stop_cycles_left -= 1
            if self._stop_cycles_left <= 0:
                self._flush()
                self.running = False

    def _flush(self) -> None:
        if self.recorder is not None:
            self.recorder.flush()
