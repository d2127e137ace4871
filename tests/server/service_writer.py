"""A writer process for the durability tests: commits rows and acknowledges each one.

``python service_writer.py DATA_DIR COUNT KIND`` commits COUNT login-failure rows, one
``KIND`` transaction each ("write" or "durable"), and prints ``ack ID`` after every commit.
"""

from __future__ import annotations

import sys
from pathlib import Path

from server.db.engine import make_engine
from server.db.sessions import Database
from server.models import LoginFailure
from server.settings import Settings


def main() -> int:
    """Write and acknowledge; exit 0 when every commit went through."""
    data_dir, count, kind = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    db = Database(make_engine(Settings(data_dir=data_dir)))
    for _ in range(count):
        with db.transaction(kind) as session:  # type: ignore[arg-type]
            row = LoginFailure(username=f"writer-{sys.argv[0][-3:]}")
            session.add(row)
            session.flush()
            row_id = row.id
        print(f"ack {row_id}", flush=True)
    db.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())
