"""`exo solve {sit,stand,walk}`: solve a motion, write its trajectory file and plots.

Prints a summary (or, with --json, {converged, iterations, solve_time_s, cost, paper_cost,
backend, out, plots, validation{passed, checks{NAME{value, limit, passed}}}}). Exit status:
0 when the solve converged and passed validation; 4 when a trajectory was written but the
solve did not converge or a validation check failed (the summary says which); 3 for an
infeasible motion (the violated limit is printed, as JSON with --json); 2 for bad parameters
or a failed solver.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

import numpy as np

from solver.cli.errors import CommandError
from solver.errors import Infeasible, InvalidParameters, SolverFailed
from solver.feasibility import require_feasible
from solver.jobs import DEFAULT_CASADI_CACHE_DIR, parse_wearer
from solver.model import build_model
from solver.ocp import BACKENDS, Progress, build_problem, parse_params, solve
from solver.ocp.casadi_cache import compile_in_background
from solver.ocp.params import PARAMS_OF
from solver.ocp.validation.actuator_checks import actuator_positions
from solver.ocp.validation.balance_checks import local_wrenches
from solver.trajectory import save
from solver.trajectory.meta_schema import finite_json
from solver.trajectory.plots import actuator_space_plots, contact_plots, joint_space_plots

INFEASIBLE_EXIT = 3
NOT_VALIDATED_EXIT = 4


def add_param_options(parser: argparse.ArgumentParser, kind: str) -> None:
    """One --option per motion parameter, typed from the dataclass default."""
    for item in fields(PARAMS_OF[kind]):
        default = item.default if item.default is not MISSING else None
        kind_of = (
            int
            if isinstance(default, int) and not isinstance(default, bool)
            else (str if isinstance(default, str) else float)
        )
        parser.add_argument(
            f"--{item.name.replace('_', '-')}",
            dest=item.name,
            type=kind_of,
            default=None,
            help=f"default {default!r}",
        )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `exo solve` and its three motions."""
    parser = subparsers.add_parser("solve", help="solve a sit, stand or walk motion")
    motions = parser.add_subparsers(dest="motion", metavar="MOTION", required=True)
    for kind in PARAMS_OF:
        sub = motions.add_parser(kind, help=f"solve the {kind} motion")
        sub.add_argument("--backend", choices=BACKENDS, default="fddp")
        sub.add_argument(
            "--out",
            type=Path,
            default=None,
            help="trajectory file (default <motion>_<backend>.traj)",
        )
        sub.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
        sub.add_argument("--json", action="store_true", help="print the summary as JSON")
        sub.add_argument(
            "--casadi-cache",
            type=Path,
            default=DEFAULT_CASADI_CACHE_DIR,
            help="cache of the casadi stage derivatives",
        )
        sub.add_argument("--wearer-height", type=float, default=None, help="stature [m]")
        sub.add_argument("--wearer-mass", type=float, default=None, help="body mass [kg]")
        add_param_options(sub, kind)
        sub.set_defaults(handler=run, motion=kind)


def wearer_argument(args: argparse.Namespace) -> dict[str, float] | None:
    """The wearer of --wearer-height and --wearer-mass, None without them."""
    if args.wearer_height is None and args.wearer_mass is None:
        return None
    if args.wearer_height is None or args.wearer_mass is None:
        raise CommandError("--wearer-height and --wearer-mass must be given together")
    return {"height_m": args.wearer_height, "body_mass_kg": args.wearer_mass}


def _print_progress(progress: Progress) -> None:
    print(
        f"  iter {progress.iteration:4d}  cost {progress.cost:12.6g}  "
        f"feasibility {progress.feasibility:9.3g}",
        file=sys.stderr,
    )


def summary(trajectory: Any, out: Path, plots: list[Path]) -> dict[str, Any]:
    """The --json contract."""
    stats = trajectory.stats
    return {
        "converged": stats.converged,
        "iterations": stats.iterations,
        "solve_time_s": stats.solve_time_s,
        "cost": stats.cost,
        "paper_cost": stats.paper_cost,
        "backend": stats.backend,
        "out": str(out),
        "plots": [str(path) for path in plots],
        "validation": trajectory.validation,
    }


def _print_text(result: dict[str, Any]) -> None:
    validation = result["validation"]
    print(
        f"{result['backend']}: converged={result['converged']} "
        f"iterations={result['iterations']} time={result['solve_time_s']:.2f} s "
        f"cost={result['cost']:.6g} paper_cost={result['paper_cost']:.6g}"
    )
    for name, item in validation["checks"].items():
        mark = "ok  " if item["passed"] else "FAIL"
        print(f"  {mark} {name:32s} {item['value']:12.5g}  (limit {item['limit']:g})")
    for name, reason in validation.get("unavailable", {}).items():
        print(f"  n/a  {name}: {reason}")
    if not result["converged"]:
        print("the solver did NOT converge")
    print(
        f"validation {'passed' if validation['passed'] else 'FAILED'}; "
        f"trajectory written to {result['out']}"
    )


def _report_infeasible(error: Infeasible, as_json: bool) -> int:
    if as_json:
        print(json.dumps({"infeasible": {"limit": error.limit, "detail": error.detail}}))
    else:
        print(f"exo solve: {error}", file=sys.stderr)
    return INFEASIBLE_EXIT


def param_values(args: argparse.Namespace) -> dict[str, Any]:
    """The motion parameters given on the command line (the others take their defaults)."""
    return {
        item.name: getattr(args, item.name)
        for item in fields(PARAMS_OF[args.motion])
        if getattr(args, item.name) is not None
    }


def run(args: argparse.Namespace) -> int:
    """Handler of `exo solve MOTION`."""
    values = param_values(args)
    out = args.out or Path(f"{args.motion}_{args.backend}.traj")
    try:
        exo = build_model(parse_wearer(wearer_argument(args)))
        problem = build_problem(exo, parse_params(args.motion, values))
    except InvalidParameters as error:
        raise CommandError(str(error)) from error
    except Infeasible as error:
        return _report_infeasible(error, args.json)
    try:
        require_feasible(problem)  # the wearer's load against Table I, before any solve
    except Infeasible as error:
        return _report_infeasible(error, args.json)
    try:
        trajectory = solve(
            problem,
            args.backend,
            on_iteration=None if args.json else _print_progress,
            casadi_cache_dir=args.casadi_cache,
        )
    except Infeasible as error:  # the casadi backend proves it with IPOPT
        return _report_infeasible(error, args.json)
    except SolverFailed as error:
        raise CommandError(str(error)) from error
    save(trajectory, out)
    plots: list[Path] = []
    if not args.no_plots:
        stem = out.name.removesuffix(".traj")
        plots = joint_space_plots(trajectory, out.parent, stem)
        positions, names = actuator_positions(exo, trajectory)
        plots += actuator_space_plots(trajectory, positions, names, out.parent, stem)
        dims = exo.description.dimensions
        plots += contact_plots(
            trajectory,
            local_wrenches(exo, trajectory),
            np.array([dims.sole_length_m / 2, dims.sole_width_m / 2]),
            float(trajectory.params["cop_margin_m"]),
            out.parent,
            stem,
        )
    result = summary(trajectory, out, plots)
    if args.json:
        print(json.dumps(finite_json(result), indent=1, allow_nan=False))
    else:
        _print_text(result)
    compiling = compile_in_background()
    if compiling:  # the process waits for them at exit: say why it has not ended yet
        print(
            f"exo solve: compiling {len(compiling)} casadi stage function(s) for later solves "
            "(about a minute; the next solve of this motion loads them)",
            file=sys.stderr,
            flush=True,
        )
    return 0 if result["converged"] and result["validation"]["passed"] else NOT_VALIDATED_EXIT
