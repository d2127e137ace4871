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
import statistics
from functools import partial

from fddp_warm_start import interleaved, median_range, print_loads, row_head, run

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
    results = interleaved(  # each walk once per round
        args.rounds, {name: partial(run, problem, None) for name, problem in problems.items()}
    )
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print(
        f"{'walk':16s} {'iterations':>14s} {'knot-it':>8s} {'wall s (range)':>20s} "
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
            f"{row_head(name, runs, 16)} {median_range(wall)} {median_range(cpu)}"
            f" {runs[0]['cost']:12.4f} {all(r['valid'] for r in runs)!s:5s}  {aim}"
        )
    print_loads(results)


if __name__ == "__main__":
    main()
