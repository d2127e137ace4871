"""`exo can layout`: the bus layout and its bus-load budget."""

from __future__ import annotations

import argparse
import json
from typing import Any

from hardware.canbus.bus_load import LOAD_LIMIT, BusBudget, layout_budget
from hardware.canbus.settings import CanSettings
from hardware.errors import BusOverloaded, ConfigError
from solver.cli.errors import CommandError


def layout_summary(settings: CanSettings, budgets: tuple[BusBudget, ...]) -> dict[str, Any]:
    """The stable JSON contract of `exo can layout --json`."""
    return {
        "rate_hz": settings.rate_hz,
        "load_limit": LOAD_LIMIT,
        "integrity": settings.integrity,
        "buses": [
            {
                "name": b.bus.name,
                "protocol": b.bus.protocol,
                "nominal_bitrate": b.bus.nominal_bitrate,
                "data_bitrate": b.bus.data_bitrate,
                "interface": b.bus.interface,
                "channel": b.bus.channel,
                "drives": list(b.bus.drives),
                "frames_per_cycle": b.frames_per_cycle,
                "payload_bytes": list(b.payload_bytes),
                "load": round(b.load, 4),
                "max_rate_hz": round(b.max_rate_hz, 1),
            }
            for b in budgets
        ],
    }


def _layout(args: argparse.Namespace) -> int:
    try:
        settings = CanSettings.from_toml(args.config) if args.config else CanSettings.default()
    except ConfigError as error:
        raise CommandError(str(error)) from error
    budgets = layout_budget(settings)
    summary = layout_summary(settings, budgets)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"CAN layout at {settings.rate_hz:g} Hz, integrity "
            f"{'on' if settings.integrity else 'off'}, budget {LOAD_LIMIT:.0%} per bus\n"
        )
        print("  bus               protocol  bit rate [Mbit/s]  drives  frames  load   max rate")
        for b in budgets:
            rates = f"{b.bus.nominal_bitrate / 1e6:g}" + (
                f" / {b.bus.data_bitrate / 1e6:g}" if b.bus.data_bitrate else ""
            )
            print(
                f"  {b.bus.name:<17} {b.bus.protocol:<9} {rates:<18} {len(b.bus.drives):>6} "
                f"{b.frames_per_cycle:>7} {b.load:>6.1%} {b.max_rate_hz:>7.0f} Hz"
            )
        print()
        for b in budgets:
            sizes = " ".join(str(n) for n in b.payload_bytes)
            print(f"  {b.bus.name}: {', '.join(b.bus.drives)}\n    frame bytes: {sizes}")
    worst = max(budgets, key=lambda b: b.load)
    if worst.load > LOAD_LIMIT:
        raise CommandError(
            str(BusOverloaded(worst.bus.name, worst.load, LOAD_LIMIT, settings.rate_hz))
        )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `exo can` and its subcommands."""
    can_parser = subparsers.add_parser("can", help="CAN bus layout and budget")
    commands = can_parser.add_subparsers(dest="can_command", metavar="SUBCOMMAND", required=True)
    layout = commands.add_parser("layout", help="the bus layout and its bus-load budget")
    layout.add_argument(
        "--config", metavar="FILE", help="TOML file with a [can] section (default: built in)"
    )
    layout.add_argument("--json", action="store_true", help="print the stable JSON contract")
    layout.set_defaults(handler=_layout)
