"""The hardware supervisor: owns the buses, the drives and the loop; answers requests.

Requests come from any thread (the process's channel): :meth:`configure`, :meth:`preflight`,
:meth:`arm`, :meth:`start`, :meth:`stop`, :meth:`estop`, :meth:`heartbeat`,
:meth:`acknowledge`, :meth:`release`; :meth:`status` and :meth:`telemetry` read. Bring-up,
enabling and fault resets are SDO work (canopen's threads) while the loop is not running;
the loop (one real-time thread, ``hardware.pacing``) runs from arming until a release or a
category 0 stop, holding the pose whenever no motion runs. Requests that move the robot
are refused with :class:`Refused` unless the lifecycle allows them.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster
from hardware.canbus.bus_load import layout_budget
from hardware.canbus.dictionary import VELOCITY_ACTUAL
from hardware.canbus.recorder import BlfRecorder
from hardware.errors import HardwareError
from hardware.motion import PreflightReport, RobotSnapshot, SetpointTable, preflight
from hardware.pacing import CyclePacer
from hardware.sim.robot import SimulatedRobot
from hardware.supervisor.engine import Command, Engine
from hardware.supervisor.faults import Fault, FaultClass
from hardware.supervisor.lifecycle import Event, Lifecycle, State
from hardware.supervisor.playback import Playback
from hardware.supervisor.recording import SampleBatch, SampleRecorder
from hardware.supervisor.settings import RobotConfiguration
from hardware.supervisor.watchdog import Watchdog
from solver.model import SOLE_FRAMES

log = logging.getLogger(__name__)
EVENTS_KEPT = 200


class Refused(HardwareError):
    """A request the supervisor will not carry out now; ``code`` says why in one word."""

    def __init__(self, code: str, message: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.details = details or {}


class Supervisor:
    """One robot: its CAN master, the simulated robot when configured, the loop.

    ``start_positions`` are the simulated actuators' positions at power-on (Table I order);
    ``blf_dir`` where each session's raw CAN traffic is recorded (None: not recorded).
    """

    def __init__(
        self,
        config: RobotConfiguration,
        start_positions: np.ndarray | None = None,
        blf_dir: Path | None = None,
    ) -> None:
        self.config = config
        self.settings = config.supervisor
        self.rate_hz = config.can.rate_hz
        self.lifecycle = Lifecycle()
        self.events: queue.SimpleQueue[dict[str, Any]] = queue.SimpleQueue()
        self.batches: queue.Queue[SampleBatch] = queue.Queue()
        self.recent: deque[dict[str, Any]] = deque(maxlen=EVENTS_KEPT)
        self.faults: list[Fault] = []
        self.session_id: int | None = None
        self.blf_dir = blf_dir
        self._lock = threading.RLock()
        self._start_positions = start_positions
        self.robot: SimulatedRobot | None = None
        self.master: CanMaster | None = None
        self.engine: Engine | None = None
        self._blf: BlfRecorder | None = None
        self._thread: threading.Thread | None = None
        self._watchdog = Watchdog(self.settings.watchdog_window_s, self._watchdog_expired)
        self.pacing = None
        self.budgets = {b.bus.name: b.load for b in layout_budget(config.can)}

    # -- events -------------------------------------------------------------------------
    def _emit(self, event: dict[str, Any]) -> None:
        # when it happened [s since the epoch]: its record may be written much later (the
        # database out of reach), and the session's times are the event's, not the write's
        event.setdefault("wall_s", time.time())
        self.recent.append(event)
        self.events.put(event)

    def _transition(self, event: Event, actor: str | None, **details: Any) -> None:
        self.lifecycle.fire(event)
        self._emit(
            {
                "kind": event.value,
                "at_s": time.perf_counter(),
                "state": self.lifecycle.state.value,
                "session_id": self.session_id,
                "actor": actor,
                **details,
            }
        )

    def _watchdog_expired(self, reason: str) -> None:
        engine = self.engine
        if engine is not None:
            engine.request(Command("stop", FaultClass.WATCHDOG, "watchdog", time.perf_counter()))
        self._emit(
            {
                "kind": "fault",
                "at_s": time.perf_counter(),
                "state": self.lifecycle.state.value,
                "session_id": self.session_id,
                "code": FaultClass.WATCHDOG.value,
                "actuator": None,
                "message": reason,
            }
        )
        self.faults.append(Fault(FaultClass.WATCHDOG, None, reason, time.perf_counter()))

    @contextlib.contextmanager
    def _sdo(self) -> Iterator[CanMaster]:
        """The master for SDO work, with the simulated robot answering from its thread."""
        if self.master is None:
            raise Refused("unconfigured", "the supervisor is not configured")
        if self.robot is None:
            yield self.master
            return
        with self.robot.serving():
            yield self.master

    # -- bring-up -----------------------------------------------------------------------
    def configure(self) -> list[dict[str, Any]]:
        """Open the buses (and start the simulated robot), find and configure every drive."""
        with self._lock:
            if self.lifecycle.state is not State.UNCONFIGURED:
                raise Refused("configured", f"already {self.lifecycle.state.value}")
            if self.settings.simulate:
                self.robot = SimulatedRobot(self.config.can, self._start_positions)
            self.master = CanMaster(self.config.can)
            with self._sdo() as master:
                reports = master.bring_up()
            self._transition(Event.CONFIGURE, None, drives=len(reports))
            return [vars(r) for r in reports]

    # -- the measured robot -------------------------------------------------------------
    def snapshot(self) -> RobotSnapshot:
        """Measured actuator positions and velocities, bus loads, drive states, EMCY."""
        names = self.config.can.drive_names
        emcy = {
            f.actuator or "?": f.message for f in self.faults if f.code is FaultClass.DRIVE_EMCY
        }
        engine = self.engine
        if engine is not None and engine.running:
            words = engine.exchange.status.statusword
            operational = {
                n: cia402.state_of(w) == cia402.OPERATION_ENABLED
                for n, w in zip(names, words, strict=True)
            }
            return RobotSnapshot(
                engine.measured_position.copy(),
                engine.measured_velocity.copy(),
                self.budgets,
                operational,
                emcy,
            )
        with self._sdo() as master:
            positions = np.array([master.nodes[n].sdo[0x6064].raw for n in names], dtype=float)
            velocities = np.array(
                [master.nodes[n].sdo[VELOCITY_ACTUAL].raw for n in names], dtype=float
            )
            states = master.states()
        scale = np.array([master._scaling[n].counts_per_unit for n in names])
        usable = (cia402.SWITCH_ON_DISABLED, cia402.READY_TO_SWITCH_ON, cia402.SWITCHED_ON)
        return RobotSnapshot(
            positions / scale,
            velocities / scale,
            self.budgets,
            {n: states[n] in (*usable, cia402.OPERATION_ENABLED) for n in names},
            emcy,
        )

    # -- session requests ---------------------------------------------------------------
    def preflight(self, table: SetpointTable) -> PreflightReport:
        """The pre-flight report of ``table`` against the limits and the measured robot."""
        if table.rate_hz != self.rate_hz:
            raise Refused("wrong_rate", f"table at {table.rate_hz:g} Hz, loop at {self.rate_hz:g}")
        return preflight(table, self.snapshot())

    def arm(self, session_id: int, table: SetpointTable, actor: str) -> PreflightReport:
        """Run the pre-flight again and, if it passes, enable the drives holding the start."""
        with self._lock:
            state = self.lifecycle.state
            if state not in (State.INACTIVE, State.HOLDING):
                raise Refused("not_ready", f"cannot arm while {state.value}")
            if self.faults:
                raise Refused("unacknowledged_faults", "acknowledge the faults first")
            report = self.preflight(table)
            if not report.passed:
                raise Refused("preflight_failed", "the pre-flight failed", report.to_dict())
            self.session_id = session_id
            previous_blf = self._open_blf(session_id)
            recorder = SampleRecorder(
                session_id,
                self.config.can.drive_names,
                1.0 / self.rate_hz,
                max(1, round(self.settings.batch_s * self.rate_hz)),
                self.batches,
            )
            if state is State.INACTIVE:
                self._start_loop(table, recorder)
            else:
                self._install(table, recorder)
            if previous_blf is not None:  # the loop records into the new file now
                previous_blf.close()
            self._transition(Event.ARM, actor, preflight_passed=True)
            return report

    def _open_blf(self, session_id: int) -> BlfRecorder | None:
        """Open the session's BLF file; the previous session's recorder, which the caller
        closes once the loop has switched to the new one (the loop's idle time writes the
        current one: two threads never write one file)."""
        previous, self._blf = self._blf, None
        if self.blf_dir is not None:
            self.blf_dir.mkdir(parents=True, exist_ok=True)
            self._blf = BlfRecorder(self.blf_dir / f"session-{session_id}.blf")
        return previous

    def _start_loop(self, table: SetpointTable, recorder: SampleRecorder) -> None:
        with self._sdo() as master:
            master.enable()
        exchange = master.start_cyclic(time.perf_counter(), self._blf)
        engine = Engine(
            exchange,
            Playback(table),
            self.lifecycle,
            self.settings,
            self._emit,
            self.robot.poll if self.robot is not None else None,
            self._watchdog,
            self._plant_load() if self.robot is not None else None,
        )
        engine.session_id = self.session_id
        engine.recorder = recorder
        self.engine = engine
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self._thread.start()

    def _plant_load(self) -> Callable[[Playback], None]:
        """The simulated load of each commanded pose: its planned load times sim_load_scale."""
        robot, scale = self.robot, self.settings.sim_load_scale
        assert robot is not None
        load = np.zeros(len(self.config.can.drive_names))

        def set_load(playback: Playback) -> None:
            np.multiply(playback.force, scale, out=load)
            robot.set_loads(load)

        return set_load

    def _install(self, table: SetpointTable, recorder: SampleRecorder) -> None:
        engine = self.engine
        assert engine is not None
        done = threading.Event()
        engine.request(Command("install", None, None, 0.0, (table, recorder, self._blf, done)))
        if not done.wait(1.0):
            raise Refused("loop_not_running", "the loop did not take the new motion")

    def _run(self) -> None:
        engine = self.engine
        assert engine is not None
        exchange = engine.exchange

        def idle(until_s: float) -> None:  # the current session's file, swapped by install
            blf = exchange.recorder
            if blf is not None:
                blf.write_pending(until_s)

        try:
            with CyclePacer(1.0 / self.rate_hz, idle=idle) as pacer:
                if not (pacer.realtime and pacer.low_latency):
                    log.warning(
                        "control loop at %g Hz without %s (not permitted to this process): "
                        "expect missed deadlines",
                        self.rate_hz,
                        " and ".join(
                            what
                            for what, held in (
                                ("SCHED_FIFO", pacer.realtime),
                                ("the 0 us CPU latency request", pacer.low_latency),
                            )
                            if not held
                        ),
                    )
                engine.cycle(pacer.wait())
                self._watchdog.arm()  # from the first cycle on: entering the pacer takes long
                while engine.running:
                    engine.cycle(pacer.wait())
                # leaving the pacer collects the garbage of the whole session (the collector
                # is paused while the loop runs): no checkpoint comes during that
                self._watchdog.disarm()
            self.pacing = pacer.stats()
        except Exception as error:  # the loop boundary: stop the drives, record why
            log.exception("control loop failed")
            engine.fault(FaultClass.INTERNAL_ERROR, repr(error), time.perf_counter())
            with contextlib.suppress(Exception):
                engine.exchange.quick_stop()
                for _ in range(self.settings.stop_cycles):
                    engine.exchange.send(engine.sent_position, engine.playback.force, 0.0)
            if self.lifecycle.state is not State.FAULT:
                self.lifecycle.fire(Event.FAULT)
        finally:
            self._watchdog.disarm()
            self.faults.extend(f for f in engine.faults if f not in self.faults)

    def start(self, session_id: int, actor: str) -> None:
        """Start the armed motion (the console must have sent a heartbeat just before)."""
        with self._lock:
            engine = self.engine
            if self.lifecycle.state is not State.ARMED or engine is None:
                raise Refused("not_armed", f"cannot start while {self.lifecycle.state.value}")
            if session_id != self.session_id:
                raise Refused("wrong_session", f"session {self.session_id} is armed")
            if self.faults or engine.faults:
                raise Refused("unacknowledged_faults", "acknowledge the faults first")
            if engine.console_deadline_s < time.perf_counter():
                raise Refused("no_heartbeat", "the console's heartbeat must run before start")
            engine.request(Command("start", None, actor, time.perf_counter()))

    def stop(self, actor: str, emergency: bool = False) -> dict[str, Any]:
        """A controlled stop (or the emergency stop's faster one); never refused."""
        code = FaultClass.EMERGENCY_STOP if emergency else FaultClass.OPERATOR_STOP
        engine = self.engine
        if engine is not None and engine.running:
            engine.request(Command("stop", code, actor, time.perf_counter()))
        return {"state": self.lifecycle.state.value, "requested": code.value}

    def wait_still(self, timeout_s: float) -> bool:
        """Wait until no motion runs (not active or stopping); whether it is still now."""
        deadline = time.perf_counter() + timeout_s
        while self.lifecycle.state in (State.ACTIVE, State.STOPPING):
            if time.perf_counter() > deadline:
                return False
            time.sleep(0.01)
        return True

    def heartbeat(self, session_id: int) -> float:
        """Renew the console's liveness token; returns its lifetime [s]."""
        engine = self.engine
        if engine is None or session_id != self.session_id:
            raise Refused("wrong_session", f"session {session_id} is not the armed one")
        engine.console_deadline_s = time.perf_counter() + self.settings.console_timeout_s
        return self.settings.console_timeout_s

    def acknowledge(self, actor: str) -> dict[str, Any]:
        """A person acknowledges the faults: cleared; from fault, the drives are reset."""
        with self._lock:
            if self.lifecycle.state is State.FAULT:
                self._end_loop()
                with self._sdo() as master:
                    master.fault_reset()
                    master.disable()
                self._transition(Event.ACKNOWLEDGE, actor)
            cleared = [f.code.value for f in self.faults]
            self.faults.clear()
            if self.engine is not None:
                self.engine.clear_faults()
            return {"state": self.lifecycle.state.value, "cleared": cleared}

    def release(self, actor: str) -> None:
        """Holding -> inactive: the loop ends and the drives are disabled (power off)."""
        with self._lock:
            if self.lifecycle.state is not State.HOLDING:
                raise Refused("not_holding", f"cannot release while {self.lifecycle.state.value}")
            self._end_loop()
            with self._sdo() as master:
                master.disable()
            self._transition(Event.RELEASE, actor)

    def _end_loop(self) -> None:
        engine, thread = self.engine, self._thread
        if engine is not None:
            engine.running = False
        if thread is not None:
            thread.join(2.0)
        if self.master is not None and self.master.cyclic is not None:
            self.master.stop_cyclic()
        if self._blf is not None:
            self._blf.close()
            self._blf = None
        self.engine, self._thread = None, None

    # -- reading ------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        """``{state, session_id, rate_hz, faults: [{code, actuator, message, at}]}``."""
        faults = list(self.faults)
        if self.engine is not None:
            faults += [f for f in self.engine.faults if f not in faults]
        engine = self.engine
        last_stop = engine.last_stop if engine is not None else None
        return {
            "state": self.lifecycle.state.value,
            "session_id": self.session_id,
            "rate_hz": self.rate_hz,
            "last_stop": None
            if last_stop is None
            else {"requested_at_s": last_stop[0], "sent_at_s": last_stop[1]},
            "faults": [
                {"code": f.code.value, "actuator": f.actuator, "message": f.message, "at": f.at_s}
                for f in faults
            ],
        }

    def soles_in_contact(self) -> tuple[str, ...]:
        """The soles on the floor where the robot is: those of the held or played row of the
        motion, or, before any motion since the drives were found, all of them (the robot is
        switched on standing or sitting: docs/supervisor.md, "Start from the measured
        pose")."""
        engine = self.engine
        if engine is None:
            return SOLE_FRAMES
        return engine.playback.soles_in_contact()

    def telemetry(self) -> dict[str, Any]:
        """The state and, while the loop runs, reference vs measured per actuator."""
        data = self.status()
        engine = self.engine
        if engine is not None:
            data["t_s"] = engine.playback.s / self.rate_hz
            data["actuators"] = list(self.config.can.drive_names)
            data["reference"] = engine.sent_position.tolist()
            data["measured"] = engine.measured_position.tolist()
        return data

    def close(self) -> None:
        """End the loop, the watchdog, the simulated robot and the buses."""
        with self._lock:
            self._end_loop()
            self._watchdog.close()
            if self.master is not None:
                self.master.close()
            if self.robot is not None:
                self.robot.close()
