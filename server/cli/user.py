"""``exo user add NAME --role ROLE``: create an account, the password read from stdin."""

from __future__ import annotations

import argparse
import getpass
import sys

from sqlalchemy import select

from server.accounts import create_user
from server.cli.options import add_data_dir, load_settings, migrated_database
from server.models import Role, User
from server.security.passwords import MIN_PASSWORD_LENGTH
from solver.cli.errors import CommandError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``user`` subcommand group."""
    parser = subparsers.add_parser("user", help="manage accounts")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    add = actions.add_parser("add", help="create an account; the password comes from stdin")
    add.add_argument("name")
    add.add_argument("--role", required=True, choices=[role.value for role in Role])
    add_data_dir(add)
    add.set_defaults(handler=add_user)


def read_password() -> str:
    """The password: prompted twice on a terminal, else the first line of stdin."""
    if sys.stdin.isatty():
        password = getpass.getpass("password: ")
        if getpass.getpass("again: ") != password:
            raise CommandError("the two passwords differ")
    else:
        password = sys.stdin.readline().rstrip("\r\n")
    if len(password) < MIN_PASSWORD_LENGTH:
        raise CommandError(f"the password needs at least {MIN_PASSWORD_LENGTH} characters")
    return password


def add_user(args: argparse.Namespace) -> int:
    """Create the account (audited) and print its id."""
    password = read_password()
    db = migrated_database(load_settings(args))
    with db.transaction("durable") as session:
        if session.scalars(select(User).where(User.username == args.name)).first():
            raise CommandError(f"user {args.name!r} exists")
        user = create_user(session, args.name, password, Role(args.role), actor=None)
    print(f"created {user.role.value} {user.username!r} (id {user.id})")
    db.dispose()
    return 0
