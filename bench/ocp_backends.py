"""Benchmark: both OCP backends on the same default problems, and Box-FDDP against
Crocoddyl's own Talos walking example on this machine.

For each motion: solve time [s] (wall, and the process CPU time), iterations, the
paper's cost (eq. (6), the same stage terms evaluated on each solution by
``solver.ocp.paper_cost``), and the worst violation of the hard constraints recomputed by the
validation. The casadi backend is warm-started from the fddp solution of the same problem (its
time excludes that solve; its NLP build time, wall and CPU, is shown and drops to a few
seconds once the stage functions are cached and compiled, at their second use; ``--cold``
builds from an empty cache, as a first use; ``save s`` is the writing of what a build made
into the cache, done after the solve as a worker does it once the job's result is stored).
The fddp walk is solved once more at the end, cold as before: the first walk of a process
maps its memory afresh, a worker's later walks find it mapped (``solver.native.heap``).

    python bench/ocp_backends.py [--motions sit stand walk] [--backends fddp casadi] [--json]
        [--cache DIR | --cold] [--fddp-library DIR]
        [--wearer-height M --wearer-mass KG] [--body-weight-support S]

Beside each figure it prints the aim of issue 15 where there is one (``AIMS_S``). ``knot-it``
is the iterations weighed by their knots: a coarse-to-fine fddp walk's coarse iterations
(:mod:`solver.ocp.fddp_coarse`) cost a quarter or a half of a fine one, and the ms per
knot-iteration divides by it. ``--fddp-library DIR`` gives fddp the solved motions of DIR
(:class:`solver.ocp.fddp_library.SolutionLibrary`, e.g. the neighbours that
``bench/fddp_warm_start.py --library DIR`` keeps) to start from. ``--wearer-height`` and
``--wearer-mass`` load a wearer into the model (without them, the default wearer) and
``--body-weight-support`` plans every motion with that share of the weight in the harness:
a patient of ordinary size walks only with support (``exo feasibility walk``), e.g. 1.6 m,
50 kg at 0.3. The aims are the default motions'; other wearers or a support print none.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from solver.errors import InvalidParameters
from solver.jobs import DEFAULT_CASADI_CACHE_DIR, parse_wearer
from solver.model import build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.casadi_cache import wait_for_background_compiles, write_pending
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.solve import solve
from solver.ocp.validation import validate
from solver.trajectory import Trajectory

# Issue 15's aims for the solve time [s] of the default motions, per (motion, backend).
AIMS_S = {
    ("walk", "fddp"): 1.0,
    ("walk", "casadi"): 8.0,
    ("sit", "casadi"): 0.5,
    ("stand", "casadi"): 0.5,
}

# Validation checks that measure a hard constraint, and how to read a violation from them.
VIOLATIONS = {
    "joint_range_violation": lambda c: c["value"],
    "joint_velocity_violation": lambda c: c["value"],
    "torque_limit_violation": lambda c: c["value"],
    "min_normal_force_N": lambda c: max(0.0, -c["value"]),
    "max_friction_ratio": lambda c: max(0.0, c["value"] - c["limit"]),
    "min_cop_margin_m": lambda c: max(0.0, -c["value"]),
    "min_com_support_margin_m": lambda c: max(0.0, -c["value"]),
    "contact_drift_m": lambda c: c["value"],
}


def worst_violation(trajectory: Trajectory) -> tuple[float, str]:
    """(largest hard-constraint violation, its check name) in the check's own unit."""
    checks = trajectory.validation["checks"]
    values = {name: read(checks[name]) for name, read in VIOLATIONS.items() if name in checks}
    name = max(values, key=values.get)
    return values[name], name


def row(motion: str, trajectory: Trajectory, aims: bool = True) -> dict[str, Any]:
    """One result line (``aims``: the issue's aim applies, i.e. a default motion)."""
    stats = trajectory.stats
    worst, where = worst_violation(trajectory)
    knot_iterations = stats.extra.get("knot_iterations", stats.iterations * trajectory.knots)
    # fddp's solve time holds the build of its shooting problems and starts (its "setup");
    # casadi's build comes before its solve
    inside = stats.extra.get("setup_time_s", 0.0)
    return {
        "motion": motion,
        "backend": stats.backend,
        "knots": trajectory.knots,
        "converged": stats.converged,
        "iterations": stats.iterations,
        "solve_time_s": stats.solve_time_s,
        "solve_cpu_s": stats.extra.get("solve_cpu_s"),
        "build_time_s": stats.extra.get("build_time_s", inside),
        "build_cpu_s": stats.extra.get("build_cpu_s", stats.extra.get("setup_cpu_s")),
        "paper_cost": stats.paper_cost,
        "worst_violation": worst,
        "worst_check": where,
        "validation_passed": trajectory.validation["passed"],
        "aim_s": AIMS_S.get((motion, stats.backend)) if aims else None,
        # a coarse-to-fine fddp solve's iterations weighed by their knots (fddp_coarse)
        "knot_iterations": knot_iterations,
        # Box-FDDP's own time, as Talos's below (built before it is timed)
        "ms_per_knot_iteration": 1e3 * (stats.solve_time_s - inside) / max(knot_iterations, 1),
    }


def cpu_s(result: dict[str, Any], name: str = "solve_cpu_s") -> str:
    """The process CPU time of a solve (or of casadi's NLP build) [s]: on a loaded host what
    the solve itself cost; '-' where there is none. casadi's build CPU leaves out gcc's
    (a child process) when it compiles the stage derivatives."""
    value = result.get(name)
    return "-" if value is None else f"{value:.2f}"


def aim(result: dict[str, Any]) -> str:
    """The issue's aim for a row's solve time and whether it is met, or '-'."""
    limit = result["aim_s"]
    if limit is None:
        return "-"
    return f"<= {limit:g} ({'met' if result['solve_time_s'] <= limit else 'not met'})"


def talos_reference() -> dict[str, Any]:
    """Box-FDDP on Crocoddyl's Talos-legs walking example (examples/bipedal_walk.py, first
    gait phase: step 0.6 m, height 0.1 m, dt 0.03 s, 35 step / 10 support knots), with one
    thread like our fddp backend (two OpenMP threads are twice slower on our shared hosts),
    with the OpenMP runtime held to one thread as ``solve_fddp`` holds it."""
    import crocoddyl
    import example_robot_data
    from crocoddyl.utils.biped import SimpleBipedGaitProblem
    from threadpoolctl import threadpool_limits

    talos = example_robot_data.load("talos_legs")
    gait = SimpleBipedGaitProblem(talos.model, "right_sole_link", "left_sole_link")
    x0 = talos.model.defaultState
    problem = gait.createWalkingProblem(x0, 0.6, 0.1, 0.03, 35, 10)
    problem.nthreads = 1
    solver = crocoddyl.SolverBoxFDDP(problem)
    with threadpool_limits(limits=1, user_api="openmp"):
        start = time.perf_counter()
        solver.solve([x0] * (problem.T + 1), problem.quasiStatic([x0] * problem.T), 100, False)
        elapsed = time.perf_counter() - start
    return {
        "knots": problem.T,
        "iterations": solver.iter,
        "solve_time_s": elapsed,
        "ms_per_knot_iteration": 1e3 * elapsed / max(solver.iter, 1) / problem.T,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=["sit", "stand", "walk"])
    parser.add_argument("--backends", nargs="+", default=["fddp", "casadi"])
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--cache",
        type=Path,
        default=DEFAULT_CASADI_CACHE_DIR,
        help="casadi stage-function cache (build time drops once warm)",
    )
    parser.add_argument(
        "--cold",
        action="store_true",
        help="casadi from an empty cache folder (a temporary one): the cold build of a first "
        "use, evaluated by CasADi (the second solve with a cache key compiles it)",
    )
    parser.add_argument("--wearer-height", type=float, default=None, help="stature [m]")
    parser.add_argument("--wearer-mass", type=float, default=None, help="body mass [kg]")
    parser.add_argument(
        "--body-weight-support",
        type=float,
        default=0.0,
        help="share [-] of the wearer-plus-robot weight the harness carries in every motion",
    )
    parser.add_argument(
        "--fddp-library",
        type=Path,
        default=None,
        help="a directory of solved motions fddp may start from (the nearest compatible one)",
    )
    args = parser.parse_args()
    library = None if args.fddp_library is None else SolutionLibrary.load(args.fddp_library)
    if args.cold:
        args.cache = Path(tempfile.mkdtemp(prefix="casadi-cold-"))
    unknown = sorted(set(args.backends) - {"fddp", "casadi"})
    if unknown:
        parser.error(f"unknown backends {unknown}: known backends are fddp, casadi")
    if (args.wearer_height is None) != (args.wearer_mass is None):
        parser.error("--wearer-height and --wearer-mass go together")
    try:
        wearer = None
        if args.wearer_height is not None:
            wearer = parse_wearer(
                {"height_m": args.wearer_height, "body_mass_kg": args.wearer_mass}
            )
        exo = build_model(wearer)
        values = (
            {"body_weight_support": args.body_weight_support} if args.body_weight_support else {}
        )
        problems = {
            motion: build_problem(exo, parse_params(motion, values)) for motion in args.motions
        }
    except InvalidParameters as error:
        parser.error(str(error))
    aims = wearer is None and not values  # the issue's aims are the default motions'
    rows = []
    for motion, problem in problems.items():
        fddp = solve(problem, "fddp", fddp_library=library)
        if "fddp" in args.backends:
            rows.append(row(motion, fddp, aims))
        if "casadi" in args.backends:  # warm-started from the fddp solve above, as the worker
            casadi = solve_casadi(problem, warm=fddp, cache_dir=args.cache)
            result = row(motion, casadi.with_validation(validate(exo, casadi)), aims)
            # the functions it built, saved after the solve as a worker saves them once the
            # job's result is stored (casadi_cache.write_pending): in no figure a user waits on
            result["deferred_save_s"] = write_pending().time_s
            rows.append(result)
    if args.cold:
        # a second use of a key compiles it in the background: let gcc finish writing into the
        # temporary folder before it goes (else the compile fails on a missing folder)
        print(
            "waiting for the background compiles before removing the temporary cache",
            file=sys.stderr,
        )
        wait_for_background_compiles()
        shutil.rmtree(args.cache, ignore_errors=True)
    # the walk's fddp solve again in this process, cold as before: a worker's walks after its
    # first, whose heap the solves before left mapped (solver.native.heap)
    again = None
    if "walk" in problems and "fddp" in args.backends:
        again = row("walk", solve(problems["walk"], "fddp", fddp_library=library), aims)
    talos = talos_reference()
    fddp_rows = [r for r in rows if r["backend"] == "fddp"]
    result = {
        "rows": rows,
        "fddp_walk_again": again,
        "talos": talos,
        "fddp_over_talos_per_knot_iteration": {
            r["motion"]: r["ms_per_knot_iteration"] / talos["ms_per_knot_iteration"]
            for r in fddp_rows
        },
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(
        f"{'motion':6s} {'backend':7s} {'knots':>5s} {'conv':>5s} {'iter':>5s} {'knot-it':>7s} "
        f"{'solve s':>8s} {'cpu s':>6s} {'build s':>8s} {'b cpu s':>7s} {'save s':>6s} "
        f"{'paper cost':>11s} "
        f"{'worst viol.':>12s} "
        f"{'(check)':24s} {'ms/knot/it':>10s} valid  aim s"
    )
    for r in rows:
        print(
            f"{r['motion']:6s} {r['backend']:7s} {r['knots']:5d} {r['converged']!s:>5s} "
            f"{r['iterations']:5d} {r['knot_iterations']:7d} "
            f"{r['solve_time_s']:8.2f} {cpu_s(r):>6s} "
            f"{r['build_time_s']:8.2f} {cpu_s(r, 'build_cpu_s'):>7s} "
            f"{cpu_s(r, 'deferred_save_s'):>6s} "
            f"{r['paper_cost']:11.5g} {r['worst_violation']:12.3g} {r['worst_check']:24s} "
            f"{r['ms_per_knot_iteration']:10.3f} {r['validation_passed']!s:5s}  {aim(r)}"
        )
    if again is not None:
        print(
            f"walk   fddp, again in this process (a worker's later walks): "
            f"{again['solve_time_s']:.2f} s (build {again['build_time_s']:.2f} s inside), "
            f"{again['iterations']} iterations, valid {again['validation_passed']}  {aim(again)}"
        )
    print(
        "fddp's build s (its shooting problems and starts) is part of its solve s; casadi's "
        "build s comes before its solve s. ms/knot/it: Box-FDDP's own time, as Talos's."
    )
    print(
        f"Talos-legs walk (Crocoddyl example): {talos['knots']} knots, "
        f"{talos['iterations']} iterations, {talos['solve_time_s']:.3f} s, "
        f"{talos['ms_per_knot_iteration']:.3f} ms per knot-iteration"
    )
    for motion, ratio in result["fddp_over_talos_per_knot_iteration"].items():
        print(f"  fddp {motion}: {ratio:.2f}x Talos per knot-iteration")


if __name__ == "__main__":
    main()
