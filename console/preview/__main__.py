"""``python -m console.preview --data-dir DIR [--port P]``: run the preview process.

Publishes its loopback port in ``DIR/preview/address.json`` once it listens, sweeps
scenes nobody opened, and stops cleanly on SIGTERM or SIGINT (withdrawing the address).
"""

from __future__ import annotations

import argparse
import os
import signal
import threading
from pathlib import Path
from types import FrameType

from console.preview import spool
from console.preview.server import PreviewServer

SWEEP_PERIOD_S = 10.0
PREVIEW_NICE = 0


def main(argv: list[str] | None = None) -> int:
    """Run until SIGTERM/SIGINT; exit 0."""
    parser = argparse.ArgumentParser(prog="python -m console.preview")
    parser.add_argument("--data-dir", type=Path, default=Path("data"))
    parser.add_argument("--port", type=int, default=0, help="loopback port (0: any free one)")
    args = parser.parse_args(argv)
    # `exo up` raises the API's priority, which its children inherit: the preview's scenes
    # are not on the stop path, so it goes back to the ordinary priority (or stays lower)
    os.setpriority(os.PRIO_PROCESS, 0, max(PREVIEW_NICE, os.getpriority(os.PRIO_PROCESS, 0)))
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    spool.preview_dir(args.data_dir)
    server = PreviewServer(args.data_dir, args.port)
    spool.write_address(args.data_dir, server.port)
    print(f"preview: viser on 127.0.0.1:{server.port}", flush=True)
    try:
        while not stop.wait(SWEEP_PERIOD_S):
            spool.sweep(args.data_dir)
    finally:
        spool.remove_address(args.data_dir)
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
