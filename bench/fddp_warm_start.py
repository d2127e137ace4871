"""Benchmark: the default fddp walk warm-started from a solved neighbour (issue 15).

For each neighbour (the same walk at another step length or apex), a library holding only
its solution seeds the default walk (:mod:`solver.ocp.fddp_library`,
:mod:`solver.ocp.fddp_transfer`); beside it the cold solve (coarse-to-fine), interleaved
round by round. Prints iterations per stage, knot-iterations, the solve's wall and process
CPU time [s] (the move onto the new soles included), the cost's relative difference to the
cold solve's and whether the validation passes (MuJoCo replay included), with the aim.

    python bench/fddp_warm_start.py [--rounds 3] [--neighbours step_length_m=0.08 ...]
        [--measured] [--library DIR] [--json]

``--library DIR`` keeps the neighbours' solutions there (solved once, loaded afterwards).
``--measured`` plans the walk from the robot's measured pose as the console does after a
stand: the pose the default stand ends in (6.7 mrad off the standing posture; a start of its
own), with the default walk from the standing posture among the neighbours
(``step_length_m=0.1``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from solver.model import build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.fddp_backend import fddp_trajectory
from solver.ocp.fddp_library import SolutionLibrary, SolvedMotion
from solver.ocp.problem import Problem
from solver.ocp.validation import validate

AIM_S = 1.0  # issue 15: the default walk planned in a second
NEIGHBOURS = (
    "step_length_m=0.08",
    "step_length_m=0.09",
    "step_length_m=0.11",
    "step_length_m=0.12",
    "step_height_m=0.04",
)


def neighbour_params(spec: str) -> dict[str, float]:
    """``name=value`` as a parameter mapping."""
    name, value = spec.split("=")
    return {name: float(value)}


def solved_neighbour(exo, spec: str, directory: Path | None) -> SolvedMotion:
    """The neighbour's solution: loaded from ``directory`` if kept there, else solved."""
    path = None if directory is None else directory / f"{spec}.npz"
    if path is not None and path.exists():
        return SolvedMotion.load(path)
    problem = build_problem(exo, parse_params("walk", neighbour_params(spec)))
    solved = SolvedMotion.of_trajectory(problem, fddp_trajectory(problem))
    if path is not None:
        directory.mkdir(parents=True, exist_ok=True)
        solved.save(path)
    return solved


def median_range(values: list[float]) -> str:
    """``median (min-max)`` of a figure over rounds [s], 20 characters wide."""
    return f"{statistics.median(values):6.2f} ({min(values):.2f}-{max(values):.2f})".rjust(20)


def interleaved(
    rounds: int, solves: dict[str, Callable[[], dict[str, Any]]]
) -> dict[str, list[dict[str, Any]]]:
    """Each solve once per round, in order, ``rounds`` times; each result with the load."""
    results: dict[str, list[dict[str, Any]]] = {name: [] for name in solves}
    for _ in range(rounds):
        for name, solve in solves.items():
            result = solve()
            result["load"] = os.getloadavg()[0]
            results[name].append(result)
    return results


def row_head(name: str, runs: list[dict[str, Any]], width: int) -> str:
    """A table row's name, iterations per stage and knot-iterations."""
    iterations = "+".join(map(str, runs[0]["iterations"]))
    return f"{name:{width}s} {iterations:>14s} {runs[0]['knot_iterations']:8d}"


def print_loads(results: dict[str, list[dict[str, Any]]]) -> None:
    """The load average's range over every run."""
    loads = [r["load"] for runs in results.values() for r in runs]
    print(f"load average during the runs: {min(loads):.1f}-{max(loads):.1f}")


def run(problem: Problem, library: SolutionLibrary | None) -> dict[str, Any]:
    """One solve of ``problem`` (from ``library`` if given) and its validation."""
    trajectory = fddp_trajectory(problem, library=library)
    stats = trajectory.stats
    stages = stats.extra.get("stages", [{"iterations": stats.iterations}])
    valid = validate(problem.exo, trajectory)["passed"]
    return {
        "iterations": [stage["iterations"] for stage in stages],
        "knot_iterations": stats.extra["knot_iterations"],
        "solve_time_s": stats.solve_time_s,
        "solve_cpu_s": stats.extra["solve_cpu_s"],
        "cost": stats.cost,
        "valid": bool(valid),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--neighbours", nargs="+", default=list(NEIGHBOURS))
    parser.add_argument("--library", type=Path, default=None)
    parser.add_argument("--measured", action="store_true", help="from a stand's end pose")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    exo = build_model()
    problem = build_problem(exo, parse_params("walk", {}))
    if args.measured:
        stand = fddp_trajectory(build_problem(exo, parse_params("stand", {})))
        joints = [float(v) for v in stand.q[-1][7:]]
        values = {"start": "measured", "start_joints_rad": joints}
        problem = build_problem(exo, parse_params("walk", values))
        if "step_length_m=0.1" not in args.neighbours:
            args.neighbours.insert(0, "step_length_m=0.1")
    neighbours = {spec: solved_neighbour(exo, spec, args.library) for spec in args.neighbours}
    libraries = {"cold": None, **{spec: SolutionLibrary([n]) for spec, n in neighbours.items()}}
    results = interleaved(  # cold, then each neighbour, each round
        args.rounds,
        {name: partial(run, problem, library) for name, library in libraries.items()},
    )
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print_table(results, "from", lambda _name: results["cold"][0]["cost"])


def print_table(
    results: dict[str, list[dict[str, Any]]], first: str, cold_cost: Callable[[str], float]
) -> None:
    """One row per solve: iterations, knot-iterations, CPU and wall time [s] (median and
    range), the largest relative cost difference to ``cold_cost(name)``, whether every run
    was valid, and the aim; then the load's range. ``first``: the first column's title."""
    print(
        f"{first:20s} {'iterations':>14s} {'knot-it':>8s} {'CPU s (range)':>20s} "
        f"{'wall s (range)':>20s} {'cost vs cold':>12s} valid  aim {AIM_S:g} s (CPU)"
    )
    for name, runs in results.items():
        cpu = [r["solve_cpu_s"] for r in runs]
        wall = [r["solve_time_s"] for r in runs]
        cold = cold_cost(name)
        relative = max(abs(r["cost"] - cold) / cold for r in runs)
        median = statistics.median(cpu)
        met = "met" if median <= AIM_S else f"not met, {median / AIM_S:.1f}x"
        print(
            f"{row_head(name, runs, 20)} {median_range(cpu)} {median_range(wall)}"
            f" {relative:12.1e} {all(r['valid'] for r in runs)!s:5s}  {met}"
        )
    print_loads(results)


if __name__ == "__main__":
    main()
