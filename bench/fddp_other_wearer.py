"""Benchmark: a patient's first walk started from another wearer's stored walk (issue 15).

One walk is solved for the stored wearer and kept in a library; each other wearer's walk is
then solved cold and from that library (``SolvedMotion.related``: the stored states moved
onto the soles, its torques scaled by the carried weights; docs/ocp.md, "A stored walk of
another wearer as the start"), interleaved round by round. Prints per wearer and start the
iterations per stage, knot-iterations, the solve's CPU and wall time [s] (median and range),
the cost's relative difference to the cold solve's, whether every validation passed (MuJoCo
replay included) and the issue's 1 s aim.

    python bench/fddp_other_wearer.py [--rounds 2] [--stored 1.75 70] [--support 0.38]
        [--wearers 1.70/65 1.80/80 ...]

A wearer beyond the library's limits (0.1 m, 15 % of carried weight) starts cold both ways.
Keep the solution store off (``RECUPERA_FDDP_LIBRARY_DIR=``).
"""

from __future__ import annotations

import argparse
from functools import partial

from fddp_warm_start import interleaved, print_table, run

from solver.jobs import parse_wearer
from solver.model import build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.fddp_backend import fddp_trajectory
from solver.ocp.fddp_library import SolutionLibrary, SolvedMotion
from solver.ocp.problem import Problem

WEARERS = ("1.70/65", "1.72/68", "1.78/73", "1.80/80", "1.75/80", "1.75/60", "1.68/62", "1.82/75")


def walk(height_m: float, mass_kg: float, support: float) -> Problem:
    wearer = parse_wearer({"height_m": height_m, "body_mass_kg": mass_kg})
    params = parse_params("walk", {"body_weight_support": support})
    return build_problem(build_model(wearer), params)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--stored", nargs=2, type=float, default=[1.75, 70.0])
    parser.add_argument("--support", type=float, default=0.38)
    parser.add_argument("--wearers", nargs="+", default=list(WEARERS), help="height/mass")
    args = parser.parse_args()
    stored_problem = walk(*args.stored, args.support)
    stored = SolvedMotion.of_trajectory(stored_problem, fddp_trajectory(stored_problem))
    library = SolutionLibrary([stored])
    solves = {}
    for spec in args.wearers:
        height, mass = (float(v) for v in spec.split("/"))
        problem = walk(height, mass, args.support)
        solves[f"{spec} cold"] = partial(run, problem, None)
        solves[f"{spec} related"] = partial(run, problem, library)
    results = interleaved(args.rounds, solves)
    print(f"stored: {args.stored[0]:g} m / {args.stored[1]:g} kg at {args.support:g} support")
    print_table(
        results, "walk, start", lambda name: results[name.replace("related", "cold")][0]["cost"]
    )


if __name__ == "__main__":
    main()
