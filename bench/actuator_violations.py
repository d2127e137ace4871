"""Benchmark: the share of solutions that violate Table I in actuator space, per backend.

Over the wearer grid and the three motions of ``bench/wearer_grid.py`` (each at the least
body-weight support the feasibility analysis gives), a solution violates Table I when any of
the validation's actuator checks fails: ``actuator_force_violation`` (N or Nm over the 570 /
662 / 176 / 28 limits, by the full hybrid model's actuation-space inverse dynamics),
``actuator_range_violation``, ``actuator_velocity_violation`` or
``actuator_unresolved_knots``. fddp keeps the tree abstraction's limits (Box-FDDP torque
boxes, joint barriers) and reports what it leaves; casadi carries the 20 actuators' limits
as hard rows (:mod:`solver.ocp.casadi_actuators`), so its share must be zero. A solve that
failed counts as a violation of its backend.

    python bench/actuator_violations.py [--out build/wearer_grid.jsonl]   # runs what is missing
    python bench/actuator_violations.py --table build/wearer_grid.jsonl   # the rows there only

Rows already in ``--out`` (the file ``bench/wearer_grid.py`` writes) are reused; with
``--table`` nothing is solved and the shares are those of the rows in the file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from wearer_grid import MOTIONS, WEARERS, read_rows, solve_row


def main() -> None:
    """Solve what is missing and print the shares per backend."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("build/wearer_grid.jsonl"))
    parser.add_argument("--table", type=Path, default=None, help="only this file's shares")
    args = parser.parse_args()
    if args.table is not None:
        print_shares(read_rows(args.table))
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    rows = read_rows(args.out)
    done = {(r["height_m"], r["mass_kg"], r["motion"], r["backend"]) for r in rows}
    for backend in ("fddp", "casadi"):
        for height, mass in WEARERS:
            for kind in MOTIONS:
                if (height, mass, kind, backend) not in done:
                    row = solve_row(height, mass, kind, backend)
                    with args.out.open("a") as stream:
                        stream.write(json.dumps(row) + "\n")
                    rows.append(row)
    print_shares(rows)


def print_shares(rows: list[dict[str, Any]]) -> None:
    """Per backend: solutions, those violating Table I, their share and the worst excess."""
    print("| backend | solutions | violating Table I | share | worst force excess [N or Nm] |")
    print("|---|---|---|---|---|")
    for backend in ("fddp", "casadi"):
        mine = [
            r for r in rows if r["backend"] == backend and r["min_body_weight_support"] is not None
        ]
        violating = [r for r in mine if r.get("table_i_violated", True)]
        worst = max(
            (r["table_i"]["actuator_force_violation"] for r in mine if "table_i" in r), default=0.0
        )
        share = len(violating) / len(mine) if mine else float("nan")
        print(f"| {backend} | {len(mine)} | {len(violating)} | {share:.0%} | {worst:.3g} |")
        for row in violating:
            what = row.get("error") or ", ".join(
                name for name in row["table_i"] if name in row["failed"]
            )
            wearer = f"{row['height_m']:.2f} m, {row['mass_kg']:.0f} kg"
            print(f"|  | {wearer} {row['motion']} | {what} | | |")


if __name__ == "__main__":
    main()
