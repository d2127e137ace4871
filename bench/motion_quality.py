"""Benchmark: how livable each planned motion is, from its trajectory file alone.

For every motion and backend: the share of loaded sole intervals whose centre of pressure is
within 1 cm of a sole edge, the smallest CoP margin [m], the peak friction ratio |f_t| / f_z,
the smallest normal force on a loaded sole [N], the lowest sole corner [m] (below 0: inside
the floor), the peak joint acceleration and jerk per joint group (finite differences of the
stored a_k, in m/s^2 or rad/s^2 and m/s^3 or rad/s^3), the validation result and, when the
trajectory carries one, its forward-simulation (``replay``) figures.

    python bench/motion_quality.py                      # solve the default motions, both backends
    python bench/motion_quality.py --save DIR           # ... and keep the .traj files in DIR
    python bench/motion_quality.py --load DIR [--replay] [--json]   # measure saved files

``--replay`` runs the forward simulation (``solver.replay``) on each trajectory with the PD
gains nominal, halved and doubled.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from solver.jobs import DEFAULT_CASADI_CACHE_DIR
from solver.model import ExoModel, build_model
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.validation.balance_checks import cop_m, local_wrenches, lowest_sole_corner_m
from solver.trajectory import Trajectory, load, save

EDGE_DISTANCE_M = 0.01
LOADED_N = 1.0  # a sole below this normal force is unloaded
# Joint groups: spine translations are in m, everything else in rad.
GROUPS = {
    "spine_xyz": ("spine_x", "spine_y", "spine_z"),
    "spine_rpy": ("spine_roll", "spine_pitch", "spine_yaw"),
    "hip": tuple(f"{s}_hip_{a}" for s in ("right", "left") for a in ("roll", "pitch", "yaw")),
    "knee": ("right_knee", "left_knee"),
    "ankle": tuple(f"{s}_ankle_{a}" for s in ("right", "left") for a in ("roll", "pitch", "yaw")),
}
MOTIONS = ("sit", "stand", "walk")
BACKENDS = ("fddp", "casadi")


def contact_figures(exo: ExoModel, traj: Trajectory) -> dict[str, float]:
    """CoP-near-edge share, minimum CoP margin [m], peak friction ratio, min loaded fz [N]
    (the validation's sole-frame wrenches and CoP)."""
    dims = exo.description.dimensions
    half = np.array([dims.sole_length_m / 2, dims.sole_width_m / 2])
    local = local_wrenches(exo, traj)
    margins, ratios, loads = [], [], []
    for k in range(traj.knots):
        for i in range(len(traj.sole_frames)):
            if not traj.in_contact[k, i]:
                continue
            wrench = local[k, i]
            loads.append(wrench[2])
            if wrench[2] < LOADED_N:
                continue
            ratios.append(np.hypot(wrench[0], wrench[1]) / wrench[2])
            margins.append(float((half - np.abs(cop_m(wrench))).min()))
    margins_a = np.array(margins)
    return {
        "cop_near_edge_share": float(np.mean(margins_a < EDGE_DISTANCE_M)),
        "min_cop_margin_m": float(margins_a.min()),
        "max_friction_ratio": float(max(ratios)),
        "min_loaded_normal_force_N": float(min(loads)),
    }


def smoothness_figures(traj: Trajectory) -> dict[str, dict[str, float]]:
    """Peak |acceleration| and |jerk| per joint group, from a_k and (a_{k+1} - a_k) / dt."""
    dt = traj.time_step_s
    jerk = np.diff(traj.a, axis=0) / dt
    result = {}
    for group, names in GROUPS.items():
        columns = [6 + traj.joint_names.index(name) for name in names]
        result[group] = {
            "acceleration": float(np.abs(traj.a[:, columns]).max()),
            "jerk": float(np.abs(jerk[:, columns]).max()),
        }
    return result


def figures(exo: ExoModel, traj: Trajectory) -> dict[str, Any]:
    """Every figure of one trajectory."""
    validation = traj.validation or {}
    failed = [n for n, c in validation.get("checks", {}).items() if not c["passed"]]
    return {
        "motion": traj.kind,
        "backend": traj.stats.backend,
        **contact_figures(exo, traj),
        "lowest_sole_corner_m": lowest_sole_corner_m(exo, traj),
        "smoothness": smoothness_figures(traj),
        "validation_passed": bool(validation.get("passed", False)),
        "failed_checks": failed,
        "solve_time_s": traj.stats.solve_time_s,
    }


def replay_figures(exo: ExoModel, traj: Trajectory) -> dict[str, Any]:
    """Forward-simulation figures with the PD gains nominal, halved and doubled."""
    from solver.replay import replay

    result = {}
    for label, scale in (("nominal", 1.0), ("half", 0.5), ("double", 2.0)):
        outcome = replay(exo, traj, gain_scale=scale)
        result[label] = outcome.to_dict()
    return result


def trajectories(args: argparse.Namespace, exo: ExoModel) -> list[Trajectory]:
    """Loaded from --load, or solved (and saved to --save)."""
    if args.load is not None:
        return [
            load(args.load / f"{motion}_{backend}.traj")
            for motion in args.motions
            for backend in BACKENDS
        ]
    result = []
    for motion in args.motions:
        problem = build_problem(exo, parse_params(motion, {}))
        for backend in BACKENDS:
            traj = solve(problem, backend, casadi_cache_dir=DEFAULT_CASADI_CACHE_DIR)
            if args.save is not None:
                args.save.mkdir(parents=True, exist_ok=True)
                save(traj, args.save / f"{motion}_{backend}.traj")
            result.append(traj)
    return result


def print_table(rows: list[dict[str, Any]]) -> None:
    """Human-readable table of the figures."""
    print(
        f"{'motion':6s} {'backend':7s} {'CoP<1cm':>8s} {'minCoP mm':>9s} {'fric':>6s} "
        f"{'min fz N':>8s} {'sole z mm':>9s} {'solve s':>7s} valid"
    )
    for r in rows:
        print(
            f"{r['motion']:6s} {r['backend']:7s} {100 * r['cop_near_edge_share']:7.1f}% "
            f"{1e3 * r['min_cop_margin_m']:9.1f} {r['max_friction_ratio']:6.3f} "
            f"{r['min_loaded_normal_force_N']:8.2f} {1e3 * r['lowest_sole_corner_m']:9.2f} "
            f"{r['solve_time_s']:7.2f} {r['validation_passed']} {' '.join(r['failed_checks'])}"
        )
    print("\npeak acceleration / jerk per group (m/s^2, m/s^3 for spine_xyz; rad otherwise)")
    print(f"{'motion':6s} {'backend':7s} " + " ".join(f"{g:>17s}" for g in GROUPS))
    for r in rows:
        cells = " ".join(
            f"{r['smoothness'][g]['acceleration']:7.2f} / {r['smoothness'][g]['jerk']:7.1f}"
            for g in GROUPS
        )
        print(f"{r['motion']:6s} {r['backend']:7s} {cells}")
    replayed = [r for r in rows if "replay" in r]
    if replayed:
        print(
            "\nreplay: fell, CoM error max [mm], slip max [mm], final sole error max [mm], "
            "contact mismatches"
        )
        for r in replayed:
            cells = "  ".join(
                f"{label}: {'FELL' if o['fell'] else 'ok'} {1e3 * o['com_error_max_m']:.1f} "
                f"{1e3 * o['slip_max_m']:.1f} {1e3 * o['final_sole_error_max_m']:.1f} "
                f"{o['contact_mismatches']}"
                for label, o in r["replay"].items()
            )
            print(f"{r['motion']:6s} {r['backend']:7s} {cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS))
    parser.add_argument("--load", type=Path, default=None, help="read <motion>_<backend>.traj")
    parser.add_argument("--save", type=Path, default=None, help="write the solved .traj files")
    parser.add_argument("--replay", action="store_true", help="forward-simulate each one")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    exo = build_model()
    rows = []
    for traj in trajectories(args, exo):
        row = figures(exo, traj)
        if args.replay:
            row["replay"] = replay_figures(exo, traj)
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print_table(rows)


if __name__ == "__main__":
    main()
