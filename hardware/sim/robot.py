"""The simulated robot: 20 simulated drives on the buses of a layout, polled by the loop.

One python-can bus object per bus (the drives on it share it and are dispatched by
COB-ID); everything reaches the master as CAN frames. :meth:`SimulatedRobot.poll` is the
robot's turn: it services heartbeats and delayed frames, then handles every frame in each
bus inbox (SYNC -> each drive sends its status and steps its plant; RPDO -> the drive
latches it; NMT and SDO -> canopen's LocalNode). The master's single-threaded loop calls it
between sending the commands and reading the status; during bring-up, when the master
blocks on SDO answers, :meth:`serving` polls from a helper thread instead.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator, Mapping, Sequence

import can

from hardware.canbus.cia402 import OPERATION_ENABLED
from hardware.canbus.dictionary import NMT_COB_ID, SYNC_COB_ID
from hardware.canbus.frame import Frame
from hardware.canbus.settings import BusSettings, CanSettings
from hardware.canbus.transport import open_bus
from hardware.sim.drive import NOISE_COUNTS, SimulatedDrive
from hardware.sim.encoder_noise import EncoderNoise
from hardware.sim.fault_injection import BusFaults, FaultInjector
from hardware.sim.load_profile import LoadProfile
from hardware.sim.polled_network import PolledNetwork
from solver.model.limits import actuators

NMT_RESET_COMMUNICATION = 0x82
NMT_ENTER_PRE_OPERATIONAL = 0x80


class SimBus:
    """The simulated side of one bus: its bus object, drives, canopen network and faults."""

    def __init__(self, settings: BusSettings, bus: can.BusABC, robot: SimulatedRobot) -> None:
        self.name = settings.name
        self.settings = settings
        self.bus = bus
        self.robot = robot
        self.sync_overflow = 240
        self.network = PolledNetwork(self.send_raw)
        self.drives: list[SimulatedDrive] = []
        self._rpdo_drive: dict[int, SimulatedDrive] = {}
        self._delayed: list[tuple[float, can.Message]] = []
        self._held: dict[str, can.Message] = {}
        self._now_s = float("-inf")
        self._is_silent = False  # the bus's state in the current poll
        self.faults: FaultInjector  # set by the robot once every bus exists
        self._bus_faults: BusFaults

    def register_rpdos(self, drive: SimulatedDrive, cob_ids: Sequence[int]) -> None:
        """Dispatch these COB-IDs to ``drive`` (called when it is configured)."""
        for cob_id in [c for c, d in self._rpdo_drive.items() if d is drive]:
            del self._rpdo_drive[cob_id]
        for cob_id in cob_ids:
            self._rpdo_drive[cob_id] = drive

    def _silent(self, now_s: float) -> bool:
        self._now_s = now_s
        faults = self._bus_faults
        if faults.silent_for_s > 0.0:
            faults.silent_until_s, faults.silent_for_s = now_s + faults.silent_for_s, 0.0
        return faults.bus_off or now_s < faults.silent_until_s

    def send_raw(self, can_id: int, data: bytes) -> None:
        """Send a canopen-made frame (SDO answer, EMCY, heartbeat) unless the bus is silent."""
        if self._bus_faults.bus_off or self._now_s < self._bus_faults.silent_until_s:
            return
        self.bus.send(Frame(arbitration_id=can_id, is_extended_id=False, data=data))

    def send_status(self, drive: SimulatedDrive, message: can.Message) -> None:
        """Send a status frame of ``drive`` (on its SYNC, in this bus's poll) through its
        frame faults."""
        if self._is_silent:
            return
        faults = drive.frame_faults
        if faults.drop_frames > 0:
            faults.drop_frames -= 1
            return
        if faults.corrupt_frames > 0:
            faults.corrupt_frames -= 1
            data = bytearray(message.data)
            data[faults.corrupt_byte] ^= 0xFF
            message.data = bytes(data)
        if faults.reorder_pending:
            faults.reorder_pending = False
            self._held[drive.name] = _copy(message)
            return
        if faults.delay_s > 0.0:
            self._delayed.append((self._now_s + faults.delay_s, _copy(message)))
            return
        self.bus.send(message)
        if self._held:
            held = self._held.pop(drive.name, None)
            if held is not None:
                self.bus.send(held)

    def poll(self, now_s: float) -> None:
        """This bus's turn: due periodic and delayed frames, then the whole inbox."""
        self._is_silent = silent = self._silent(now_s)
        bus_faults = self._bus_faults
        if bus_faults.error_frames:
            for error_class, status in bus_faults.error_frames:
                self.bus.send(
                    Frame(
                        arbitration_id=error_class,
                        is_error_frame=True,
                        is_extended_id=False,
                        data=bytes([0, status, 0, 0, 0, 0, 0, 0]),
                    )
                )
            bus_faults.error_frames.clear()
        if now_s >= self.network.next_due_s:  # a heartbeat is due (every 20 ms or so)
            for task in self.network.due_tasks(now_s):
                if not silent:
                    drive_faults = self.robot.heartbeat_faults.get(task.can_id)
                    if drive_faults is None or not drive_faults.heartbeat_silent:
                        self.send_raw(task.can_id, task.data)
        if self._delayed:
            due = [m for t, m in self._delayed if t <= now_s]
            self._delayed = [(t, m) for t, m in self._delayed if t > now_s]
            for message in due if not silent else ():
                self.bus.send(message)
        recv, drives, rpdo_drive = self.bus.recv, self.drives, self._rpdo_drive
        while (message := recv(0.0)) is not None:
            if silent:
                continue
            cob_id = message.arbitration_id
            if cob_id == SYNC_COB_ID:
                counter = message.data[0] if message.data else None
                for drive in drives:
                    drive.on_sync(counter, now_s)
            elif (drive := rpdo_drive.get(cob_id)) is not None:
                drive.on_rpdo(cob_id, message.data, now_s)
            else:
                self.network.notify(cob_id, message.data, message.timestamp)
                if cob_id == NMT_COB_ID:
                    self._finish_boot()
                    for drive in drives:
                        drive.on_nmt()
        for drive in drives:
            if drive.state == OPERATION_ENABLED:  # the only state 0x6007 acts in
                drive.check_connection(now_s)

    def _finish_boot(self) -> None:
        # a node in INITIALISING (after a reset) sends its boot-up and enters PRE-OPERATIONAL
        for drive in self.drives:
            if drive.node.nmt.state == "INITIALISING":
                drive.node.nmt.send_command(NMT_ENTER_PRE_OPERATIONAL)


def _copy(message: can.Message) -> Frame:
    return Frame(
        arbitration_id=message.arbitration_id,
        is_extended_id=False,
        data=bytes(message.data),
        is_fd=message.is_fd,
        bitrate_switch=message.bitrate_switch,
    )


class SimulatedRobot:
    """The 20 drives of Table I on the buses of ``settings``.

    start_positions: the actuators' positions at start (m or rad, Table I order; mid-range
    if omitted); seed: the encoder-noise generator's seed. The robot opens its own bus
    objects (python-can ``virtual`` in tests and the demo) and must be :meth:`close`d.
    """

    def __init__(
        self,
        settings: CanSettings,
        start_positions: Sequence[float] | None = None,
        seed: int = 0,
    ) -> None:
        specs = actuators()
        if start_positions is None:
            start_positions = [(s.lower + s.upper) / 2 for s in specs]
        noise = EncoderNoise(NOISE_COUNTS, seed)
        index = {spec.name: i for i, spec in enumerate(specs)}
        self.settings = settings
        self.buses: list[SimBus] = []
        self.drives: list[SimulatedDrive] = []
        for bus_settings in settings.buses:
            sim_bus = SimBus(bus_settings, open_bus(bus_settings), self)
            sim_bus.sync_overflow = settings.sync_counter_overflow or 240
            for name in bus_settings.drives:
                i = index[name]
                drive = SimulatedDrive(specs[i], i + 1, sim_bus, start_positions[i], noise)
                sim_bus.network.add_node(drive.node)
                sim_bus.drives.append(drive)
                self.drives.append(drive)
            self.buses.append(sim_bus)
        self.drives.sort(key=lambda d: d.node_id)
        self._by_name: Mapping[str, SimulatedDrive] = {d.name: d for d in self.drives}
        self.faults = FaultInjector(self.drives, [b.name for b in self.buses])
        self.heartbeat_faults = {0x700 + d.node_id: self.faults.drives[d.name] for d in self.drives}
        for sim_bus in self.buses:
            sim_bus.faults = self.faults
            sim_bus._bus_faults = self.faults.buses[sim_bus.name]
        for drive in self.drives:  # power-on: boot-up message, then PRE-OPERATIONAL
            drive.node.nmt.send_command(NMT_RESET_COMMUNICATION)
            drive.node.nmt.send_command(NMT_ENTER_PRE_OPERATIONAL)
        self._serving: threading.Thread | None = None

    def drive(self, name: str) -> SimulatedDrive:
        """The simulated drive of an actuator."""
        return self._by_name[name]

    def poll(self, now_s: float) -> None:
        """The robot's turn (see the module docstring); ``now_s`` is the loop's clock [s]."""
        for sim_bus in self.buses:
            sim_bus.poll(now_s)

    def place(self, positions: Sequence[float]) -> None:
        """Put every actuator at rest at ``positions`` (m or rad, Table I order), as if the
        robot had been powered up there (tests and demos start each scenario from a pose)."""
        for drive, position in zip(self.drives, positions, strict=True):
            drive.plant.x, drive.plant.v, drive.x_ref = float(position), 0.0, float(position)
            drive.load_index = 0

    def set_loads(self, forces: Sequence[float]) -> None:
        """The load (N or Nm, Table I order) of the pose just commanded, held until the next
        call: the supervisor's loop sets it each cycle after sending the command frames.

        A drive applies a command at the SYNC after its frame, and a robot's load follows
        the motion its drives execute: so each drive takes up the load with the next
        command frame it latches (:meth:`SimulatedDrive.on_rpdo`), together with that
        frame's feed-forward. (Applied at once, the load led the feed-forward by a cycle: at
        a step of the planned force the position loop alone carried the step for a cycle,
        and a validated walk saturated an ankle motor.)
        """
        for drive, force in zip(self.drives, forces, strict=True):
            drive.next_load = [float(force)]

    def apply_load(self, profile: LoadProfile) -> None:
        """Run ``profile`` (one sample per cycle period) from the command each drive latches
        next on, the load of that command first (as :meth:`set_loads`)."""
        for i, drive in enumerate(self.drives):
            drive.next_load = profile.resampled(i, self.settings.period_s)

    @contextlib.contextmanager
    def serving(self, period_s: float = 0.0005) -> Iterator[None]:
        """Poll from a helper thread (with ``time.monotonic``) while the block runs: for the
        master's bring-up, whose SDO transfers block until the drives answer."""
        stop = threading.Event()
        failure: list[BaseException] = []

        def serve() -> None:
            try:
                while not stop.is_set():
                    self.poll(time.monotonic())
                    stop.wait(period_s)
            except BaseException as error:  # handed to the caller's thread below
                failure.append(error)
                raise

        thread = threading.Thread(target=serve, name="simulated-robot", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join(timeout=5.0)
        if failure:
            raise failure[0]

    def close(self) -> None:
        """Shut every bus object down."""
        for sim_bus in self.buses:
            sim_bus.bus.shutdown()
