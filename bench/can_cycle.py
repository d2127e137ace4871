"""The 20 simulated drives on the default layout, paced at 250, 500 and 1000 Hz in one thread.

Prints per rate the achieved period (median / p99 / max), the share of missed deadlines, the
CPU share of the loop thread and the load of every bus, each the median over ``--repeats``
runs. A cycle is the supervisor's: send SYNC and the 20 commands, give the simulated robot
its turn (the drives decode, step their servo plants, answer), receive and check the 20
status frames. Pacing: hardware.pacing (sleep then spin, SCHED_FIFO and the 0 us CPU
latency request where permitted, GC paused in the loop and collected between runs).
``--record FILE`` adds one run at the highest rate that records the traffic to BLF (packed
in the idle time, written by the recorder's writer process), and reads it back.

    python bench/can_cycle.py [--seconds 10] [--repeats 3] [--record /tmp/can.blf]

Instruction counts (the machine is shared, wall time is noisy): ``--marked N`` runs N
unpaced cycles at the top rate between two ``os.getppid()`` calls (with ``--record FILE``,
recording and writing every frame), so that
``valgrind --tool=callgrind --dump-before=getppid python bench/can_cycle.py --marked 300``
writes the N cycles alone into the dump ``callgrind.out.<pid>.2`` (divide its total by N).
With ``--parts``, the three parts of each cycle are called through three C functions so that
``callgrind_annotate --inclusive=yes`` gives each one on its own: the master's ``send``
through ``operator.call`` (``_operator_call``), the robot's ``poll`` through a
``functools.partial`` (``partial_vectorcall``), the master's ``receive`` through ``map``
(``map_next``); each must show N calls (300 with ``--marked 300``).
"""

from __future__ import annotations

import argparse
import functools
import math
import operator
import os
import statistics
import time
from collections import Counter

import can

from hardware.canbus import cia402
from hardware.canbus.bring_up import CanMaster
from hardware.canbus.bus_load import layout_budget
from hardware.canbus.cyclic import CyclicExchange
from hardware.canbus.recorder import BlfRecorder
from hardware.canbus.settings import CanSettings
from hardware.pacing import CyclePacer, PacingStats
from hardware.sim.robot import SimulatedRobot


def _run(
    exchange: CyclicExchange,
    robot: SimulatedRobot,
    start: list[float],
    rate_hz: float,
    seconds: float,
    recorder: BlfRecorder | None = None,
) -> tuple[PacingStats, Counter[str]]:
    """One paced run of ``seconds``; a slow sine on every drive (2 mm or 0.02 rad, 0.5 Hz)."""
    faults: Counter[str] = Counter()
    amplitude = [0.002 if s.unit == "m" else 0.02 for s in exchange.scalings]
    forces = [0.0] * len(start)
    positions = list(start)
    exchange.recorder = recorder
    idle = recorder.write_pending if recorder is not None else None
    with CyclePacer(1.0 / rate_hz, idle=idle) as pacer:
        for k in range(round(seconds * rate_hz)):
            pacer.wait()
            now = time.monotonic()
            s = math.sin(math.pi * k / rate_hz)
            for i in range(len(positions)):
                positions[i] = start[i] + amplitude[i] * s
            exchange.send(positions, forces, now)
            robot.poll(now)
            for fault in exchange.receive(now):
                faults[type(fault).__name__] += 1
    exchange.recorder = None
    return pacer.stats(), faults


def _marked(
    exchange: CyclicExchange,
    robot: SimulatedRobot,
    start: list[float],
    rate_hz: float,
    n: int,
    recorder: BlfRecorder | None = None,
    parts: bool = False,
) -> None:
    """``n`` unpaced cycles of the bench's motion between two os.getppid() calls (callgrind's
    dump markers); with a recorder, every frame recorded and written in the cycle; with
    ``parts``, each part called through its own C function (see the module docstring)."""
    amplitude = [0.002 if s.unit == "m" else 0.02 for s in exchange.scalings]
    forces = [0.0] * len(start)
    positions = list(start)
    exchange.recorder = recorder
    now = time.monotonic()
    for k in range(-100, n):  # 100 cycles to warm up, outside the markers
        if k == 0:
            os.getppid()
        now += 1.0 / rate_hz
        s = math.sin(math.pi * k / rate_hz)
        for i in range(len(positions)):
            positions[i] = start[i] + amplitude[i] * s
        if parts:
            operator.call(exchange.send, positions, forces, now)
            functools.partial(robot.poll, now)()
            for _ in map(exchange.receive, (now,)):
                pass
        else:
            exchange.send(positions, forces, now)
            robot.poll(now)
            exchange.receive(now)
        if recorder is not None:
            recorder.write_pending()
    os.getppid()
    exchange.recorder = None


def _recover(exchange: CyclicExchange, robot: SimulatedRobot, start: list[float]) -> None:
    """Back to OPERATION ENABLED through the cyclic controlword (after a stall tripped 0x6007)."""
    for controlword in cia402.RECOVERY_CONTROLWORDS:
        exchange.set_controlword(controlword)
        for _ in range(3):
            now = time.monotonic()
            exchange.send(start, [0.0] * len(start), now)
            robot.poll(now)
            exchange.receive(now)
            time.sleep(exchange.settings.period_s)
    assert all(robot.drive(n).state == cia402.OPERATION_ENABLED for n in exchange.names)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="per run (default 10)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per rate (default 3)")
    parser.add_argument("--rates", type=float, nargs="+", default=[250.0, 500.0, 1000.0])
    parser.add_argument("--record", metavar="FILE", help="one recorded run at the top rate")
    parser.add_argument("--marked", type=int, default=0, help="unpaced cycles between markers")
    parser.add_argument("--parts", action="store_true", help="with --marked: parts apart")
    args = parser.parse_args()
    if args.marked:
        args.rates, args.repeats = [max(args.rates)], 0
    if not args.marked:
        print(f"{args.repeats} runs of {args.seconds:g} s per rate; medians over the runs\n")
        header = "  rate   period median    p99      max    missed   CPU    link faults"
        print(header + "   realtime  latency 0 us")
    loads = {}
    for rate in args.rates:
        settings = CanSettings.default().with_rate(rate).with_channel_prefix(f"bench{rate:g}-")
        robot, master = SimulatedRobot(settings), CanMaster(settings)
        try:
            with robot.serving():
                reports = master.bring_up()
                master.enable()
            by_name = {r.name: r.position for r in reports}
            start = [by_name[n] for n in settings.drive_names]
            exchange = master.start_cyclic(time.monotonic())
            if args.marked:
                recorder = BlfRecorder(args.record) if args.record else None
                _marked(exchange, robot, start, rate, args.marked, recorder, args.parts)
                if recorder is not None:
                    recorder.close()
                print(f"  {args.marked} cycles at {rate:g} Hz between the markers")
                continue
            runs = []
            for _ in range(args.repeats):
                _recover(exchange, robot, start)
                runs.append(_run(exchange, robot, start, rate, args.seconds))
            stats = [r[0] for r in runs]
            faults = sum((r[1] for r in runs), Counter())
            med = {
                key: statistics.median(getattr(s, key) for s in stats)
                for key in (
                    "period_median_s",
                    "period_p99_s",
                    "period_max_s",
                    "missed_share",
                    "cpu_share",
                )
            }
            us = {key: value * 1e6 for key, value in med.items() if key.endswith("_s")}
            print(
                f"  {rate:>4g}   {us['period_median_s']:8.1f} us {us['period_p99_s']:8.1f}"
                f" {us['period_max_s']:8.0f}  {med['missed_share']:7.2%} {med['cpu_share']:6.1%}"
                f"   {sum(faults.values()):>6}       {stats[0].realtime!s:<9}"
                f" {stats[0].low_latency}"
            )
            if faults:
                print(f"         faults over all runs: {dict(faults)}")
            print("         missed per run: " + ", ".join(f"{s.missed_share:.2%}" for s in stats))
            loads[rate] = layout_budget(settings)
            if args.record and rate == max(args.rates):
                _recover(exchange, robot, start)
                recorder = BlfRecorder(args.record)
                stat, _ = _run(exchange, robot, start, rate, args.seconds, recorder)
                written = recorder.close()
                read = sum(1 for _ in can.LogReader(args.record))
                print(
                    f"         recorded run: missed {stat.missed_share:.2%}, frames recorded "
                    f"{recorder.frames_recorded}, written {written}, read back {read}"
                )
        finally:
            master.close()
            robot.close()
    if not loads:
        return
    print("\n  bus load per bus (default layout, 6 x CAN FD 1 / 5 Mbit/s)")
    names = [b.bus.name for b in next(iter(loads.values()))]
    print("  rate  " + "".join(f"{n:>16}" for n in names))
    for rate, budgets in loads.items():
        print(f"  {rate:>4g}  " + "".join(f"{b.load:>16.1%}" for b in budgets))


if __name__ == "__main__":
    main()
