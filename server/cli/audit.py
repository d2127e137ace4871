"""``exo audit verify``: recompute the audit log's hash chain."""

from __future__ import annotations

import argparse

from server.audit import anchor, chain
from server.cli.options import add_data_dir, load_settings, migrated_database
from solver.cli.errors import CommandError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``audit`` subcommand group."""
    parser = subparsers.add_parser("audit", help="audit trail")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    verify = actions.add_parser("verify", help="check that no audit entry was altered")
    add_data_dir(verify)
    verify.set_defaults(handler=run_verify)


def run_verify(args: argparse.Namespace) -> int:
    """Exit 0 when the chain is intact; raise with the first altered entry otherwise."""
    settings = load_settings(args)
    db = migrated_database(settings)
    try:
        head = anchor.read_head(anchor.head_path(settings.data_dir))
    except anchor.AnchorUnreadable as error:
        raise CommandError(str(error)) from error
    with db.session("read") as session:
        report = chain.verify(session, head)
    db.dispose()
    if not report.ok:
        raise CommandError(f"audit entry {report.first_bad_id}: {report.reason}")
    print(f"audit chain intact ({report.entries} entries)")
    return 0
