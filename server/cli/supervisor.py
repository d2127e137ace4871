"""``exo supervisor``: the hardware supervisor process (also ``python -m server.cli.supervisor``).

One per robot, separate from the API and the workers. Without ``--config`` it runs the
embedded default: the simulated robot on the virtual buses at 1 kHz. ``--config FILE``
names the real buses and drives (TOML, ``[can]`` and ``[supervisor]``; docs/supervisor.md).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from pathlib import Path
from types import FrameType

from hardware.errors import HardwareError
from hardware.supervisor.settings import RobotConfiguration
from server.cli.options import add_data_dir, load_settings, log_as, migrated_database
from server.supervisor.channel import ChannelError, socket_path
from solver.cli.errors import CommandError

SHUTDOWN_STOP_S = 3.0
GIL_SWITCH_INTERVAL_S = 0.001
PROCESS_NICE = -10  # longest wait for a running motion's controlled stop on SIGTERM


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The supervisor's options."""
    add_data_dir(parser)
    parser.add_argument(
        "--config", type=Path, default=None, help="TOML file of the buses and the supervisor"
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``supervisor`` subcommand."""
    parser = subparsers.add_parser("supervisor", help="run the hardware supervisor process")
    add_arguments(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Serve until SIGTERM/SIGINT; the loop stops the robot into a held posture on the way out."""
    from server.supervisor.process import SupervisorProcess

    log_as("supervisor")
    # canopen logs each SDO transfer (INFO); its warnings are news (the bring-up raises none:
    # hardware/canbus/bring_up.py, docs/can-protocol.md)
    logging.getLogger("canopen").setLevel(logging.WARNING)
    _prioritise(logging.getLogger(__name__))
    settings = load_settings(args)
    try:
        config = (
            RobotConfiguration.from_toml(args.config)
            if args.config
            else RobotConfiguration.default()
        )
    except HardwareError as error:
        raise CommandError(f"invalid configuration: {error}") from error
    db = migrated_database(settings)
    try:
        process = SupervisorProcess(db, settings.data_dir, config)
    except (HardwareError, ChannelError) as error:
        raise CommandError(f"the robot could not be brought up: {error}") from error
    done = threading.Event()

    def stop(_signum: int, _frame: FrameType | None) -> None:
        done.set()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    log = logging.getLogger(__name__)
    if process.aborted:
        log.info(
            "marked sessions %s aborted (left running by a previous supervisor)", process.aborted
        )
    log.info("listening on %s at %g Hz", socket_path(settings.data_dir), config.can.rate_hz)
    done.wait()
    process.supervisor.stop("shutdown")
    process.supervisor.wait_still(SHUTDOWN_STOP_S)  # the controlled stop first, then close
    process.close()
    db.dispose()
    return 0


def _prioritise(log: logging.Logger) -> None:
    """Give this process's threads the CPU and the GIL quickly: the loop thread runs
    SCHED_FIFO (``hardware.pacing``), but it waits for the GIL whenever another thread of this
    process holds it, so those threads run at a raised priority (nice -10 where permitted)
    and hand the GIL over every 1 ms instead of 5 ms."""
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    try:
        os.setpriority(os.PRIO_PROCESS, 0, PROCESS_NICE)
    except PermissionError:
        log.warning("cannot raise the supervisor's priority (nice %d): not permitted", PROCESS_NICE)


def main() -> int:
    """Run the supervisor without the root ``exo`` parser (used by ``exo up``)."""
    parser = argparse.ArgumentParser(prog="exo supervisor")
    add_arguments(parser)
    try:
        return run(parser.parse_args())
    except CommandError as error:
        print(f"exo supervisor: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
