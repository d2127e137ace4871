"""`exo model info|urdf`: inspect the tree-abstraction model and write its URDF."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from solver.cli.errors import CommandError
from solver.model import (
    SOLE_FRAMES,
    ModelError,
    Wearer,
    actuators,
    build_model,
    posture,
    posture_names,
)
from solver.model.support import margin_in_polygon_m, support_polygon_m


def _wearer(args: argparse.Namespace) -> Wearer | None:
    given = (args.wearer_height is not None, args.wearer_mass is not None)
    if not any(given):
        return None
    if not all(given):
        raise CommandError("--wearer-height and --wearer-mass must be given together")
    try:
        return Wearer(height_m=args.wearer_height, body_mass_kg=args.wearer_mass)
    except ModelError as error:
        raise CommandError(str(error)) from error


def model_summary(wearer: Wearer | None) -> dict[str, Any]:
    """The stable JSON contract of `exo model info --json` (SI units)."""
    exo = build_model(wearer)
    model = exo.model
    joints = []
    for name in exo.joint_names:
        joint_id = model.getJointId(name)
        index = model.joints[joint_id].idx_q
        joints.append(
            {
                "name": name,
                "type": "prismatic"
                if "JointModelP" in model.joints[joint_id].shortname()
                else "revolute",
                "lower": float(model.lowerPositionLimit[index]),
                "upper": float(model.upperPositionLimit[index]),
            }
        )
    return {
        "model_identity": exo.identity,
        "total_mass_kg": exo.total_mass_kg(),
        "robot_mass_kg": exo.description.masses.total_kg(),
        "wearer": None
        if wearer is None
        else {"height_m": wearer.height_m, "body_mass_kg": wearer.body_mass_kg},
        "nq": model.nq,
        "nv": model.nv,
        "floating_base": "root_joint (free flyer: xyz m + quaternion xyzw)",
        "com_standing_m": [float(c) for c in exo.com_m(posture(exo, "standing"))],
        "joints": joints,
        "actuators": [
            {
                "name": a.name,
                "kind": a.kind,
                "submechanism": a.submechanism,
                "limit": a.limit,
                "max_velocity": a.max_velocity,
                "lower": a.lower,
                "upper": a.upper,
            }
            for a in actuators()
        ],
    }


def _print_text(summary: dict[str, Any]) -> None:
    unit = {"prismatic": "m", "revolute": "rad"}
    print(f"Recupera-Reha tree abstraction  (model {summary['model_identity'][:12]})")
    print(f"  nq = {summary['nq']}, nv = {summary['nv']}  (floating base + 20 joints)")
    print(
        f"  total mass = {summary['total_mass_kg']:.3f} kg"
        f"  (robot {summary['robot_mass_kg']:.3f} kg)"
    )
    cx, cy, cz = summary["com_standing_m"]
    print(f"  CoM in 'standing' = ({cx:.4f}, {cy:.4f}, {cz:.4f}) m")
    print("\n  joint                 type        lower      upper")
    for joint in summary["joints"]:
        print(
            f"  {joint['name']:<20}  {joint['type']:<9}  {joint['lower']:>8.3f}  "
            f"{joint['upper']:>8.3f} {unit[joint['type']]}"
        )
    print("\n  actuator              kind    limit     max vel    range")
    for act in summary["actuators"]:
        force, speed, stroke = (
            ("N", "m/s", "m") if act["kind"] == "linear" else ("Nm", "rad/s", "rad")
        )
        print(
            f"  {act['name']:<20}  {act['kind']:<6}  {act['limit']:>5.0f} {force:<3} "
            f"{act['max_velocity']:>5.2f} {speed:<5}  [{act['lower']:.3f}, "
            f"{act['upper']:.3f}] {stroke}"
        )


def _info(args: argparse.Namespace) -> int:
    summary = model_summary(_wearer(args))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_text(summary)
    return 0


def _urdf(args: argparse.Namespace) -> int:
    exo = build_model(_wearer(args))
    out = Path(args.out)
    if out.is_dir():
        raise CommandError(f"--out {out} is a directory; give a file name such as {out}/exo.urdf")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(exo.urdf)
    print(f"wrote {out} ({exo.model.nv - 6} joints, {exo.total_mass_kg():.2f} kg)")
    return 0


def _export(args: argparse.Namespace) -> int:
    from solver.hybrid.export import export_files

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {out} is a file; give a directory")
    for path in export_files(out, build_model(_wearer(args))):
        print(f"wrote {path}")
    return 0


def _posture(args: argparse.Namespace) -> int:
    exo = build_model(_wearer(args))
    try:
        q = posture(exo, args.name)
    except ModelError as error:
        raise CommandError(str(error)) from error
    polygon = support_polygon_m(exo, q, SOLE_FRAMES)
    com = exo.com_m(q)
    report = {
        "posture": args.name,
        "q": [float(x) for x in q],
        "joints": {name: float(q[exo.joint_q_index(name)]) for name in exo.joint_names},
        "com_m": [float(c) for c in com],
        "com_support_margin_m": margin_in_polygon_m(com, polygon),
        "soles_m": {
            frame: [float(x) for x in exo.frame_placement(q, frame).translation]
            for frame in SOLE_FRAMES
        },
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(
        f"posture {args.name!r}: CoM = ({com[0]:.4f}, {com[1]:.4f}, {com[2]:.4f}) m, "
        f"{report['com_support_margin_m'] * 100:.1f} cm inside the support polygon"
    )
    for name, value in report["joints"].items():
        if value:
            print(f"  {name:<20} {value:+.3f}")
    return 0


def _add_wearer_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--wearer-height", type=float, metavar="M", help="wearer stature in m (with --wearer-mass)"
    )
    parser.add_argument(
        "--wearer-mass",
        type=float,
        metavar="KG",
        help="wearer body mass in kg (with --wearer-height)",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `exo model` and its subcommands."""
    model = subparsers.add_parser("model", help="inspect and export the exoskeleton model")
    commands = model.add_subparsers(dest="model_command", metavar="SUBCOMMAND", required=True)
    info = commands.add_parser("info", help="joints, ranges, mass, CoM and actuator table")
    info.add_argument("--json", action="store_true", help="print the stable JSON contract")
    _add_wearer_options(info)
    info.set_defaults(handler=_info)
    urdf = commands.add_parser("urdf", help="write the tree-abstraction URDF")
    urdf.add_argument("--out", required=True, metavar="FILE", help="URDF file to write")
    _add_wearer_options(urdf)
    urdf.set_defaults(handler=_urdf)
    export = commands.add_parser(
        "export", help="write tree.urdf, spanning_tree.urdf and closures.yaml (hybrid model)"
    )
    export.add_argument("--out", required=True, metavar="DIR", help="directory to write into")
    _add_wearer_options(export)
    export.set_defaults(handler=_export)
    named = commands.add_parser("posture", help="a named reference posture and its balance")
    named.add_argument("name", help=f"one of: {', '.join(posture_names())}")
    named.add_argument("--json", action="store_true", help="print JSON")
    _add_wearer_options(named)
    named.set_defaults(handler=_posture)
