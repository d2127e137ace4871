"""Benchmark: every motion for a grid of wearers, with the body-weight support it needs.

For each wearer (stature [m], body mass [kg]) and motion: the feasibility analysis
(:mod:`solver.feasibility`: least support, binding actuator, and for a sit or stand too
fast for that support its least duration), then a solve at that support (and duration)
with each backend, and its figures: converged, iterations, solve time [s], validation
passed (and the checks that failed), the largest Table I excess in actuator space
(``actuator_force_violation`` [N or Nm], range [m or rad], velocity) and the replay's CoM
error [m]. Each finished solve is appended to ``--out`` (JSON lines) as it ends, so a long
run can be read while it goes and resumed (rows already there are skipped).

    python bench/wearer_grid.py [--backends fddp casadi] [--out build/wearer_grid.jsonl]
    python bench/wearer_grid.py --table build/wearer_grid.jsonl   # print the table only
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from solver.errors import SolverError
from solver.feasibility import analyse_motion
from solver.jobs import DEFAULT_CASADI_CACHE_DIR
from solver.model import Wearer, build_model
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.validation.actuator_checks import TABLE_I_CHECKS

WEARERS = ((1.50, 45.0), (1.50, 110.0), (1.75, 70.0), (1.95, 45.0), (1.95, 110.0))
MOTIONS = ("sit", "stand", "walk")


def solve_row(height_m: float, mass_kg: float, kind: str, backend: str) -> dict[str, Any]:
    """Feasibility and one solve at the least support; the figures as a JSON-ready row."""
    exo = build_model(Wearer(height_m, mass_kg))
    answer = analyse_motion(exo, parse_params(kind, {}))
    row: dict[str, Any] = {
        "height_m": height_m,
        "mass_kg": mass_kg,
        "motion": kind,
        "backend": backend,
        "min_body_weight_support": answer.min_body_weight_support,
        "limiting": answer.limiting,
    }
    if answer.min_body_weight_support is None:
        return row
    values: dict[str, Any] = {"body_weight_support": answer.min_body_weight_support}
    pace = analyse_motion(exo, parse_params(kind, values))
    if not pace.feasible and pace.field == "duration_s" and pace.min_duration_s is not None:
        values["duration_s"] = pace.min_duration_s
        row.update(duration_s=pace.min_duration_s, too_fast=pace.limiting)
    params = parse_params(kind, values)
    start = time.perf_counter()
    try:
        trajectory = solve(
            build_problem(exo, params), backend, casadi_cache_dir=DEFAULT_CASADI_CACHE_DIR
        )
    except SolverError as error:
        row.update(error=str(error), wall_s=time.perf_counter() - start)
        return row
    checks = trajectory.validation["checks"]
    row.update(
        converged=trajectory.stats.converged,
        iterations=trajectory.stats.iterations,
        solve_time_s=trajectory.stats.solve_time_s,
        wall_s=time.perf_counter() - start,
        passed=trajectory.validation["passed"],
        failed=sorted(name for name, item in checks.items() if not item["passed"]),
        table_i={name: checks[name]["value"] for name in TABLE_I_CHECKS},
        table_i_violated=any(not checks[name]["passed"] for name in TABLE_I_CHECKS),
        replay_com_error_m=checks["replay_com_error_m"]["value"],
    )
    return row


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Rows of a JSON-lines result file (none if it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def print_table(rows: list[dict[str, Any]]) -> None:
    """The docs/wearer.md table: least support per motion and the solve figures."""
    print(
        "| wearer | motion | least support | binding | backend | converged | iterations "
        "| solve [s] | validation | Table I excess | replay CoM error [mm] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    # a sit or stand planned at its least duration, not the default, says so in its motion
    for row in rows:
        wearer = f"{row['height_m']:.2f} m, {row['mass_kg']:.0f} kg"
        support = row["min_body_weight_support"]
        motion = row["motion"] + (f" ({row['duration_s']:g} s)" if "duration_s" in row else "")
        head = f"| {wearer} | {motion} | {'none' if support is None else f'{support:.2f}'}"
        head += f" | {row['limiting'].split(' ')[0]} | {row['backend']}"
        if "error" in row:
            print(f"{head} | {row['error']} | | | | | |")
            continue
        if "passed" not in row:
            print(f"{head} | not solved | | | | | |")
            continue
        validation = "passed" if row["passed"] else "FAILED: " + ", ".join(row["failed"])
        excess = max(row["table_i"]["actuator_force_violation"], 0.0)
        print(
            f"{head} | {'yes' if row['converged'] else 'no'} | {row['iterations']} "
            f"| {row['solve_time_s']:.1f} | {validation} | {excess:.3g} "
            f"| {1000 * row['replay_com_error_m']:.1f} |"
        )


def main() -> None:
    """Run the grid (resuming ``--out``) and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", nargs="+", default=["fddp", "casadi"])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS))
    parser.add_argument("--out", type=Path, default=Path("build/wearer_grid.jsonl"))
    parser.add_argument("--table", type=Path, default=None, help="only print this file's table")
    args = parser.parse_args()
    if args.table is not None:
        print_table(read_rows(args.table))
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = {(r["height_m"], r["mass_kg"], r["motion"], r["backend"]) for r in read_rows(args.out)}
    for backend in args.backends:
        for height, mass in WEARERS:
            for kind in args.motions:
                if (height, mass, kind, backend) in done:
                    continue
                row = solve_row(height, mass, kind, backend)
                with args.out.open("a") as stream:
                    stream.write(json.dumps(row) + "\n")
                print(json.dumps(row), flush=True)
    print_table(read_rows(args.out))


if __name__ == "__main__":
    main()
