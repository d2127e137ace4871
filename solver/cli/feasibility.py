"""`exo feasibility {sit,stand,walk}`: can this wearer do this motion, and with what support.

Prints whether the motion is feasible with the given ``--body-weight-support`` (default 0)
and, for a sit or stand, ``--duration-s``; the least support that makes it feasible, a sit's
or stand's least duration, and the limit that binds (with --json: {motion,
body_weight_support, feasible, min_body_weight_support (null when no support does),
limiting, limiting_share, static_force_share, detail}, and for a sit or stand duration_s,
min_duration_s (null when no duration up to 10 s does) and dynamic_force_share). Exit
status 0 when feasible, 3 when not (as `exo solve` for an infeasible motion), 2 for bad
parameters. No solve runs: :mod:`solver.feasibility` loads the motion's reference postures
statically and a sit's or stand's reference blend with its speeds and accelerations.
"""

from __future__ import annotations

import argparse
import json

from solver.cli.errors import CommandError
from solver.cli.solve import INFEASIBLE_EXIT, add_param_options, param_values, wearer_argument
from solver.errors import InvalidParameters
from solver.feasibility import analyse_motion
from solver.jobs import parse_wearer
from solver.model import build_model
from solver.ocp import parse_params
from solver.ocp.params import PARAMS_OF


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `exo feasibility` and its three motions."""
    parser = subparsers.add_parser(
        "feasibility", help="whether a wearer can do a motion, and the body-weight support needed"
    )
    motions = parser.add_subparsers(dest="motion", metavar="MOTION", required=True)
    for kind in PARAMS_OF:
        sub = motions.add_parser(kind, help=f"feasibility of the {kind} motion")
        sub.add_argument("--json", action="store_true", help="print the answer as JSON")
        sub.add_argument("--wearer-height", type=float, default=None, help="stature [m]")
        sub.add_argument("--wearer-mass", type=float, default=None, help="body mass [kg]")
        add_param_options(sub, kind)
        sub.set_defaults(handler=run, motion=kind)


def run(args: argparse.Namespace) -> int:
    """Handler of `exo feasibility MOTION`."""
    try:
        exo = build_model(parse_wearer(wearer_argument(args)))
        params = parse_params(args.motion, param_values(args))
    except InvalidParameters as error:
        raise CommandError(str(error)) from error
    answer = analyse_motion(exo, params)
    if args.json:
        print(json.dumps(answer.to_dict(), indent=1))
    else:
        least = answer.min_body_weight_support
        pace = ""
        if answer.duration_s is not None and least is not None:
            slowest = answer.min_duration_s
            pace = f"; duration {answer.duration_s:g} s, least " + (
                "none suffices" if slowest is None else f"{slowest:g} s"
            )
        print(
            f"{args.motion}: {'feasible' if answer.feasible else 'NOT feasible'} with "
            f"body_weight_support {answer.support:g}; least support "
            f"{'none suffices' if least is None else f'{least:.2f}'}{pace}; "
            f"limiting: {answer.limiting}"
        )
        print(f"  {answer.detail}")
    return 0 if answer.feasible else INFEASIBLE_EXIT
