"""``exo up``: migrate, then run the API server, one worker and the hardware supervisor
(each supervised: restarted with backoff) until Ctrl-C, SIGTERM or SIGHUP; the 3D preview
process (``console.preview``) starts with the first preview, supervised too.

The children run in process groups of their own (:mod:`server.cli.worker_supervisor`), so
the signal reaches this process only; it stops them at once, the hardware supervisor's
controlled stop first (beside the worker's and the preview's), while the API closes its
connections, and waits for them before it exits."""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import socket
import sys
import threading
from pathlib import Path
from types import FrameType

from sqlalchemy import func, select

from server.accounts import create_user
from server.cli.options import add_data_dir, load_settings, log_as, migrated_database
from server.cli.preview_supervisor import PreviewSupervisor
from server.cli.worker_supervisor import WorkerSupervisor
from server.db.sessions import Database
from server.models import Role, User
from solver.cli.errors import CommandError

FIRST_ADMIN = "admin"
API_NICE = -5  # see _prioritise


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``up`` subcommand."""
    parser = subparsers.add_parser("up", help="run the whole service (API and a worker)")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (0: any free one)")
    parser.add_argument(
        "--robot-config",
        type=Path,
        default=None,
        help="TOML of the robot's buses and supervisor (default: the simulated robot)",
    )
    add_data_dir(parser)
    parser.set_defaults(handler=run)


def ensure_first_admin(db: Database) -> str | None:
    """Create ``admin`` with a random one-time password if there is no account yet."""
    with db.transaction("durable") as session:
        if session.scalar(select(func.count()).select_from(User)):
            return None
        password = secrets.token_urlsafe(12)
        create_user(
            session, FIRST_ADMIN, password, Role.ADMIN, actor=None, must_change_password=True
        )
    return password


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise CommandError(f"cannot listen on {host}:{port}: {error.strerror}") from error
    sock.listen(128)
    return sock


def _print_welcome(url: str, one_time_password: str | None) -> None:
    print(f"Recupera-Reha service at {url}  (API {url}/api/v1, docs {url}/docs)")
    print(f"Therapist console: {url}/console/")
    if one_time_password:
        print(f"First login: user '{FIRST_ADMIN}', one-time password: {one_time_password}")
        print("  (shown once; the console asks you to choose your own password first)")
    else:
        print("Log in with an existing account; add one with: exo user add NAME --role ROLE")
    print("Stop with Ctrl-C.", flush=True)


def _prioritise() -> None:
    """The API carries the stop path: nice API_NICE where permitted, above the preview (0)
    and the worker (10), below the hardware supervisor (-10); each child sets its own."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, API_NICE)
    except PermissionError:
        print(
            f"exo up: cannot raise the API's priority (nice {API_NICE}): not permitted",
            file=sys.stderr,
        )


def _stop_children(
    robot: WorkerSupervisor, worker: WorkerSupervisor, preview: PreviewSupervisor
) -> None:
    """Stop the hardware supervisor (its controlled stop), the worker (it hands its job back)
    and the preview side by side; return when all three have exited."""
    others = [threading.Thread(target=stop, daemon=True) for stop in (worker.stop, preview.stop)]
    for thread in others:
        thread.start()
    robot.stop()
    for thread in others:
        thread.join()


def run(args: argparse.Namespace) -> int:
    """Run until SIGINT, SIGTERM or SIGHUP, then stop the children and exit 0."""
    # Imported here, not at the top: every `exo` command imports this module to build
    # its parser, and the web stack costs about a second of start-up.
    import uvicorn

    from server.api.app import create_app

    log_as("service")  # the API's own lines (its warm-up, the latency request) beside uvicorn's
    _prioritise()
    settings = load_settings(args)
    db = migrated_database(settings)
    one_time_password = ensure_first_admin(db)
    sock = _bind(args.host, args.port)
    host, port = sock.getsockname()[:2]
    supervisor = WorkerSupervisor(settings)
    robot_args = ("--config", str(args.robot_config.resolve())) if args.robot_config else ()
    robot = WorkerSupervisor(
        settings, module="server.cli.supervisor", label="hardware supervisor", extra_args=robot_args
    )
    preview = PreviewSupervisor(settings)
    app = create_app(settings, db)
    app.state.worker_liveness = supervisor.liveness
    app.state.supervisor_liveness = robot.liveness
    app.state.start_preview = preview.ensure_started
    app.state.preview_liveness = preview.liveness
    server = uvicorn.Server(uvicorn.Config(app, log_level="info"))
    stopping = threading.Thread(
        target=_stop_children, args=(robot, supervisor, preview), name="stop", daemon=True
    )

    uvicorn_exit = server.handle_exit

    def on_signal(signum: int, frame: FrameType | None) -> None:
        uvicorn_exit(signum, frame)  # the server closes (a second Ctrl-C: at once)
        if stopping.ident is None:  # the first signal
            stopping.start()

    # uvicorn handles SIGINT and SIGTERM with ``server.handle_exit`` while it runs and
    # re-raises the signal it caught once it stopped; these handlers absorb that.
    server.handle_exit = on_signal
    for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, on_signal)
    supervisor.start()
    robot.start()
    try:
        _print_welcome(
            f"http://{host if ':' not in host else f'[{host}]'}:{port}", one_time_password
        )
        server.run(sockets=[sock])
    finally:
        if stopping.ident is None:  # the server stopped without a signal
            _stop_children(robot, supervisor, preview)
        else:
            stopping.join()
        sock.close()
    return 0
