"""`exo hybrid info|check|resolve`: the full series-parallel hybrid model."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
import pinocchio as pin

from solver.cli.errors import CommandError
from solver.hybrid import (
    HybridModel,
    HybridModelError,
    actuation_inverse_dynamics_fixed,
    build_hybrid_model,
    sample_reachable,
)
from solver.hybrid.reachability import reachable_share


def hybrid_summary(hybrid: HybridModel) -> dict[str, Any]:
    """The stable JSON contract of `exo hybrid info --json`."""
    subs = [
        {
            "name": s.name,
            "type": s.kind,
            "spanning_tree_joints": len(s.joints),
            "constraints": s.constraint_count,
            "independent": len(s.independent),
            "actuated": len(s.actuated),
            "passive": len(s.joints) - len(set(s.independent) | set(s.actuated)),
            "cut_joints": len(s.cuts),
        }
        for s in hybrid.submechanisms
    ]
    return {
        **hybrid.counts(),
        "submechanisms": subs,
        "independent_joints": list(hybrid.independent_names),
        "actuators": list(hybrid.actuator_names),
        "library": str(hybrid.library),
    }


def hybrid_check(hybrid: HybridModel, samples: int, seed: int) -> dict[str, Any]:
    """Worst residuals of the explicit constraints over reachable random configurations."""
    rng = np.random.default_rng(seed)
    worst = {
        "phi_m": 0.0,
        "KG": 0.0,
        "Kg_minus_k": 0.0,
        "round_trip": 0.0,
        "virtual_power_relative": 0.0,
        "com_difference_m": 0.0,
    }
    tree_data, data = hybrid.exo.model.createData(), hybrid.model.createData()
    for y in sample_reachable(hybrid.exo, samples, seed=seed, margin=1e-3):
        yd, ydd = rng.normal(size=20), rng.normal(size=20)
        motion = hybrid.resolve(y, yd, ydd)
        G = hybrid.last_G.copy()
        phi, K, k = hybrid.implicit_constraints(motion.q, motion.qd)
        worst["phi_m"] = max(worst["phi_m"], float(np.linalg.norm(phi)))
        worst["KG"] = max(worst["KG"], float(np.abs(K @ G).max()))
        worst["Kg_minus_k"] = max(
            worst["Kg_minus_k"], float(np.abs(K @ (motion.qdd - G @ ydd) - k).max())
        )
        u = actuation_inverse_dynamics_fixed(hybrid, y, yd, ydd)
        base = np.array([0, 0, 0, 0, 0, 0, 1.0])
        tau_q = pin.rnea(
            hybrid.model,
            data,
            np.concatenate([base, motion.q]),
            np.concatenate([np.zeros(6), motion.qd]),
            np.concatenate([np.zeros(6), motion.qdd]),
        )[6:]
        power = float(tau_q @ motion.qd)
        act_power = float(u @ hybrid.actuator_velocities(y, yd))
        worst["virtual_power_relative"] = max(
            worst["virtual_power_relative"], abs(act_power - power) / max(abs(power), 1e-9)
        )
        act = hybrid.actuator_positions(y)
        # from a guess 0.002 (m or rad, rms) off, as the supervisor's last state would be:
        # starting at y itself, Newton would have nothing to do and could not fail
        guess = np.clip(y + rng.normal(scale=0.002, size=20), *hybrid.independent_limits)
        y_back = hybrid.independent_from_actuators(act, y_guess=guess)
        worst["round_trip"] = max(worst["round_trip"], float(np.abs(y_back - y).max()))
        q_tree = pin.neutral(hybrid.exo.model)
        q_tree[7:] = y
        com_tree = pin.centerOfMass(hybrid.exo.model, tree_data, q_tree)
        com = pin.centerOfMass(hybrid.model, hybrid.data, np.concatenate([base, motion.q]))
        worst["com_difference_m"] = max(
            worst["com_difference_m"], float(np.linalg.norm(com - com_tree))
        )
    return {
        "samples": samples,
        "worst": worst,
        "reachable_share": reachable_share(hybrid.exo, samples=50_000, seed=seed),
    }


def _info(args: argparse.Namespace) -> int:
    summary = hybrid_summary(build_hybrid_model())
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"full hybrid model: n = {summary['spanning_tree_joints']} spanning-tree joints, "
        f"n_c = {summary['constraints']} constraints, m = {summary['independent']} "
        f"independent, p = {summary['actuated']} actuated"
    )
    print("\n  submechanism      type          tree  constr  indep  act  passive")
    for s in summary["submechanisms"]:
        print(
            f"  {s['name']:<16}  {s['type']:<12} {s['spanning_tree_joints']:>5} "
            f"{s['constraints']:>7} {s['independent']:>6} {s['actuated']:>4} {s['passive']:>8}"
        )
    return 0


def _check(args: argparse.Namespace) -> int:
    if args.samples < 1:
        raise CommandError(f"--samples must be at least 1, got {args.samples}")
    report = hybrid_check(build_hybrid_model(), args.samples, args.seed)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"worst over {report['samples']} reachable configurations:")
    for name, value in report["worst"].items():
        print(f"  {name:<24} {value:.3e}")
    print("reachable share of the Table II box:")
    for name, value in report["reachable_share"].items():
        print(f"  {name:<26} {value:.4f}")
    return 0


def _resolve(args: argparse.Namespace) -> int:
    try:
        y = json.loads(args.y)
    except json.JSONDecodeError as error:
        raise CommandError(f"--y is not a JSON list: {error}") from error
    hybrid = build_hybrid_model()
    try:
        motion = hybrid.resolve(y)
        act = hybrid.actuator_positions(y)
    except HybridModelError as error:
        raise CommandError(str(error)) from error
    if args.json:
        print(
            json.dumps(
                {
                    "joints": list(hybrid.joint_names),
                    "q": motion.q.tolist(),
                    "actuators": dict(zip(hybrid.actuator_names, act.tolist(), strict=True)),
                },
                indent=2,
            )
        )
        return 0
    for name, value in zip(hybrid.joint_names, motion.q, strict=True):
        print(f"{name:<32} {value:+.9f}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `exo hybrid` and its subcommands."""
    hybrid = subparsers.add_parser("hybrid", help="full series-parallel hybrid model")
    commands = hybrid.add_subparsers(dest="hybrid_command", metavar="SUBCOMMAND", required=True)
    info = commands.add_parser("info", help="spanning-tree joints and constraints per submechanism")
    info.add_argument("--json", action="store_true", help="print the stable JSON contract")
    info.set_defaults(handler=_info)
    check = commands.add_parser("check", help="loop-closure residuals over random configurations")
    check.add_argument("--samples", type=int, default=100, help="configurations (default 100)")
    check.add_argument("--seed", type=int, default=0, help="random seed")
    check.add_argument("--json", action="store_true", help="print JSON")
    check.set_defaults(handler=_check)
    resolve = commands.add_parser("resolve", help="q = gamma(y) in spanning_tree.urdf order")
    resolve.add_argument(
        "--y",
        required=True,
        metavar="JSON_LIST",
        help="the 20 independent joints (m, rad) in tree-abstraction order",
    )
    resolve.add_argument("--json", action="store_true", help="print JSON")
    resolve.set_defaults(handler=_resolve)
