"""Benchmark: cold fddp walks over step length, apex and a supported patient (issue 15).

Each walk is solved cold (coarse-to-fine, no library) and validated (MuJoCo replay
included), round by round; prints the iterations per level, knot-iterations, the median
(range) of the solve's wall and CPU time [s], the paper's cost and whether every round is
valid, with the aim of the default walk (1 s). The walks: the default, step 0.08 m and
0.12 m, apex 0.04 m, and a 1.60 m / 50 kg wearer at 0.3 body-weight support (docs/ocp.md,
"The drives' inertia").

    python bench/fddp_cold_walks.py [--rounds 3] [--walks default "step 0.08" ...] [--json]

Keep the solution store off (``RECUPERA_FDDP_LIBRARY_DIR=``) for the figures to be cold.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from typing import Any

from fddp_warm_start import run

from solver.jobs import parse_wearer
from solver.model import build_model
from solver.ocp import build_problem, parse_params

AIM_S = 1.0  # issue 15: a walk planned in a second
# name -> (walk parameters, wearer (height [m], mass [kg]) or None for the default model)
WALKS: dict[str, tuple[dict[str, float], tuple[float, float] | None]] = {
    "default": ({}, None),
    "step 0.08": ({"step_length_m": 0.08}, None),
    "step 0.12": ({"step_length_m": 0.12}, None),
    "apex 0.04": ({"step_height_m": 0.04}, None),
    "1.60/50 at 0.3": ({"body_weight_support": 0.3}, (1.6, 50.0)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--walks", nargs="+", default=list(WALKS), choices=list(WALKS))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    problems = {}
    for name in args.walks:
        values, wearer = WALKS[name]
        person = None
        if wearer is not None:
            person = parse_wearer({"height_m": wearer[0], "body_mass_kg": wearer[1]})
        exo = build_model(person)
        problems[name] = build_problem(exo, parse_params("walk", values))
    results: dict[str, list[dict[str, Any]]] = {name: [] for name in problems}
    for _ in range(args.rounds):  # interleaved: each walk once per round
        for name, problem in problems.items():
            result = run(problem, None)
            result["load"] = os.getloadavg()[0]
            results[name].append(result)
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print(
        f"{'walk':16s} {'iterations':>12s} {'knot-it':>8s} {'wall s (range)':>20s} "
        f"{'CPU s (range)':>20s} {'cost':>12s} valid  aim {AIM_S:g} s (default walk)"
    )
    for name, runs in results.items():
        wall = [r["solve_time_s"] for r in runs]
        cpu = [r["solve_cpu_s"] for r in runs]
        median = statistics.median(wall)
        aim = ""
        if name == "default":
            aim = "met" if median <= AIM_S else f"not met, {median / AIM_S:.1f}x"
        print(
            f"{name:16s} {'+'.join(map(str, runs[0]['iterations'])):>12s} "
            f"{runs[0]['knot_iterations']:8d} "
            + f"{median:6.2f} ({min(wall):.2f}-{max(wall):.2f})".rjust(20)
            + " "
            + f"{statistics.median(cpu):6.2f} ({min(cpu):.2f}-{max(cpu):.2f})".rjust(20)
            + f" {runs[0]['cost']:12.4f} {all(r['valid'] for r in runs)!s:5s}  {aim}"
        )
    loads = [r["load"] for runs in results.values() for r in runs]
    print(f"load average during the runs: {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
