"""``exo worker``: a job queue worker process (also ``python -m server.cli.worker``)."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from types import FrameType

from server.cli.options import add_data_dir, load_settings, log_as, migrated_database
from server.errors import RunnerNotFound
from server.queue.worker import Worker
from solver.cli.errors import CommandError

# Solving is batch work: on the robot's computer the hardware supervisor's loop and the API
# come first (a solve at nice 0 beside a holding loop made it start cycles 44 ms late on a
# loaded 2-core machine). Raising one's own niceness needs no privilege.
WORKER_NICE = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The worker's options."""
    add_data_dir(parser)
    parser.add_argument("--worker-id", default=None, help="name in leases (default host:pid)")
    parser.add_argument("--max-jobs", type=int, default=None, help="exit after this many jobs")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``worker`` subcommand."""
    parser = subparsers.add_parser("worker", help="run solver jobs from the queue")
    add_arguments(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Work the queue until SIGTERM/SIGINT; a running job is handed back on the way out."""
    log_as("worker")
    os.setpriority(os.PRIO_PROCESS, 0, max(WORKER_NICE, os.getpriority(os.PRIO_PROCESS, 0)))
    settings = load_settings(args)
    db = migrated_database(settings)
    try:
        worker = Worker(db, settings, worker_id=args.worker_id)
    except RunnerNotFound as error:
        raise CommandError(str(error)) from error

    def stop(_signum: int, _frame: FrameType | None) -> None:
        worker.stop()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    logging.getLogger(__name__).info("%s polling %s", worker.worker_id, settings.job_runner)
    worker.run(max_jobs=args.max_jobs)
    db.dispose()
    return 0


def main() -> int:
    """Run the worker without the root ``exo`` parser (used by ``exo up``)."""
    parser = argparse.ArgumentParser(prog="exo worker")
    add_arguments(parser)
    try:
        return run(parser.parse_args())
    except CommandError as error:
        print(f"exo worker: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
