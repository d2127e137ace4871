"""The solver's one public face for the service: check, run, result type, errors.

Contract with the server (``server`` codes against exactly this module)::

    check_params(kind, params, *, wearer) -> None  # POST /motions answers 422 at once
    run_motion(kind, params, *, wearer, on_progress, should_cancel) -> MotionResult

kind in {"sit", "stand", "walk"}; ``params`` are the motion parameters of
``solver.ocp.params`` plus an optional "backend" ("fddp" | "casadi", default "fddp");
``wearer`` is {"height_m", "body_mass_kg"} or None. ``on_progress`` receives
{"iteration", "cost", "feasibility", "fraction"} per solver iteration; ``should_cancel`` is
polled each iteration and True raises :class:`JobCancelled`. Bad parameters raise
InvalidParameters(field, reason); an unreachable motion raises Infeasible(limit, detail); a
motion the wearer's load makes infeasible with the requested ``body_weight_support`` raises
InsufficientSupport (both an InvalidParameters on "body_weight_support" and an Infeasible
naming the Table I actuator, :mod:`solver.feasibility`), a sit or stand too fast for it
InsufficientDuration (the same on "duration_s"); a diverged solve raises
SolverFailed(backend, detail). All derive from SolverError. ``check_params`` applies
exactly the parsing and the feasibility analysis that ``run_motion`` starts with.

Pinocchio, Crocoddyl, CasADi and matplotlib are imported when a motion is first checked or
run, not when this module is: the API process and the worker import the result and error
types of this door at start-up, and those libraries cost about 1.5 s to import. A worker
calls ``warm_up()`` (a runner module's optional hook) once before it polls, so its first job
does not pay for the imports and the default model's hybrid build either.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from solver.cache import cache_dir
from solver.errors import (
    Infeasible,
    InsufficientDuration,
    InsufficientSupport,
    InvalidParameters,
    JobCancelled,
    SolverError,
    SolverFailed,
)
from solver.model.errors import ModelError
from solver.model.wearer import Wearer

# The casadi backend's stage derivatives take tens of seconds to build and depend only on the
# model and the transcription; the worker keeps them here between jobs.
DEFAULT_CASADI_CACHE_DIR = cache_dir("casadi")
# Solved motions the fddp backend starts a new solve from (the nearest compatible one:
# solver.ocp.fddp_store); every converged, validated fddp solve adds its own. The variable,
# read when this module is imported, moves the folder; set empty, it turns the store off.
FDDP_LIBRARY_VARIABLE = "RECUPERA_FDDP_LIBRARY_DIR"  # not EXO_: the server settings' prefix


def _fddp_library_dir() -> Path | None:
    value = os.environ.get(FDDP_LIBRARY_VARIABLE)
    if value is None:
        return cache_dir("fddp-library")
    return Path(value) if value else None


DEFAULT_FDDP_LIBRARY_DIR = _fddp_library_dir()

__all__ = [
    "Infeasible",
    "InsufficientDuration",
    "InsufficientSupport",
    "InvalidParameters",
    "JobCancelled",
    "MotionResult",
    "SolverError",
    "SolverFailed",
    "check_params",
    "run_motion",
]


@dataclass(frozen=True)
class MotionResult:
    """What a finished job stores.

    trajectory_file: the versioned trajectory file (docs/trajectory-format.md);
    content_hash: sha256 hex of those bytes; summary: converged, iterations, solve_time_s,
    cost, paper_cost, backend, validation_passed (False when a hard-limit or target check
    failed: the job finished but the motion must not be played) and for fddp the start of
    the solve ("solved neighbour" or "another wearer's solve" from the solution store,
    else the cold solve's first stage, e.g. "coarse, 4 x the time step"); validation:
    {"passed",
    "checks": {NAME: {"value", "limit", "passed"}}, "unavailable"}; series: "t" [s] and
    knee/hip/ankle positions [m, rad], downsampled for plots.
    """

    trajectory_file: bytes
    content_hash: str
    summary: dict[str, Any]
    validation: dict[str, Any]
    series: dict[str, list[float]]

    @property
    def validation_passed(self) -> bool:
        """The solver's own verdict on its trajectory (limits, start pose, replay, ...)."""
        return bool(self.validation.get("passed", False))


def parse_wearer(wearer: Mapping[str, Any] | None) -> Wearer | None:
    """Wearer from {"height_m", "body_mass_kg"}; InvalidParameters names the bad field."""
    if wearer is None:
        return None
    expected = ("height_m", "body_mass_kg")
    for key in wearer:
        if key not in expected:
            raise InvalidParameters(f"wearer.{key}", f"unknown; known: {', '.join(expected)}")
    for key in expected:
        if key not in wearer:
            raise InvalidParameters(f"wearer.{key}", "missing")
        value = wearer[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidParameters(f"wearer.{key}", f"must be a number, got {value!r}")
    try:
        return Wearer(
            height_m=float(wearer["height_m"]), body_mass_kg=float(wearer["body_mass_kg"])
        )
    except ModelError as error:
        field = (
            "wearer.height_m" if getattr(error, "field", "") == "height" else "wearer.body_mass_kg"
        )
        raise InvalidParameters(field, str(error)) from error


def split_backend(params: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """(backend, motion parameters) from the job parameters."""
    from solver.ocp import BACKENDS

    values = dict(params)
    backend = values.pop("backend", "fddp")
    if backend not in BACKENDS:
        raise InvalidParameters(
            "backend", f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}"
        )
    return backend, values


def check_params(
    kind: str, params: Mapping[str, Any], *, wearer: Mapping[str, Any] | None = None
) -> tuple[str, Any]:
    """Parse job ``params`` of motion ``kind`` as :func:`run_motion` does: (backend, parsed).

    With a ``wearer``, the feasibility analysis runs too (:mod:`solver.feasibility`, about
    0.1-10 s: the reference postures and, once per process, the kinematic hybrid model).
    Raises InvalidParameters(field, reason) naming the first bad parameter, and
    InsufficientSupport when the requested ``body_weight_support`` is below what the
    wearer's load needs, InsufficientDuration when a sit or stand is too fast for it (a
    motion out of kinematic reach is left to the job, which reports its Infeasible).
    """
    from solver.ocp import parse_params

    backend, motion_params = split_backend(params)
    parsed = parse_params(kind, motion_params)
    if wearer is not None:
        from solver.feasibility import analyse_motion
        from solver.model import build_model

        answer = analyse_motion(build_model(parse_wearer(wearer)), parsed)
        if not answer.feasible and answer.limiting_share is not None:
            raise answer.refusal()
    return backend, parsed


def run_motion(
    kind: str,
    params: dict[str, Any],
    *,
    wearer: dict[str, Any] | None,
    on_progress: Callable[[dict[str, Any]], None],
    should_cancel: Callable[[], bool],
    casadi_cache_dir: Path | None = DEFAULT_CASADI_CACHE_DIR,
    fddp_library_dir: Path | None = DEFAULT_FDDP_LIBRARY_DIR,
) -> MotionResult:
    """Build, solve, validate and serialise one motion (see the module docstring).

    casadi_cache_dir: cache of the casadi backend's stage functions (None: no cache).
    fddp_library_dir: the solved motions an fddp solve starts from and adds to
    (:mod:`solver.ocp.fddp_store`; None: every solve cold, nothing kept).
    """
    from solver.feasibility import require_feasible
    from solver.model import build_model
    from solver.ocp import build_problem, solve
    from solver.ocp.fddp_library import SolvedMotion
    from solver.ocp.fddp_store import SolutionStore
    from solver.trajectory import to_bytes
    from solver.trajectory.plots import downsample

    backend, parsed = check_params(kind, params)
    exo = build_model(parse_wearer(wearer))
    problem = build_problem(exo, parsed)
    require_feasible(problem)
    store = SolutionStore(fddp_library_dir) if fddp_library_dir is not None else None
    trajectory = solve(
        problem,
        backend,
        on_iteration=lambda p: on_progress(p.to_dict()),
        should_cancel=should_cancel,
        casadi_cache_dir=casadi_cache_dir,
        fddp_library=store.library_for(problem) if store else None,
    )
    stats = trajectory.stats
    passed = bool((trajectory.validation or {}).get("passed", False))
    if store and backend == "fddp" and stats.converged and passed:
        store.keep(problem, SolvedMotion.of_trajectory(problem, trajectory))
    payload = to_bytes(trajectory)
    summary = {
        "converged": stats.converged,
        "iterations": stats.iterations,
        "solve_time_s": stats.solve_time_s,
        "cost": stats.cost,
        "paper_cost": stats.paper_cost,
        "backend": stats.backend,
        "validation_passed": passed,
    }
    if backend == "fddp":
        summary["start"] = stats.extra.get("start")
    return MotionResult(
        payload,
        hashlib.sha256(payload).hexdigest(),
        summary,
        trajectory.validation or {},
        downsample(trajectory),
    )


def after_job() -> None:
    """What a worker calls after each job's outcome is stored (and before it polls again):
    the casadi stage functions the job built are written to their cache folder
    (:func:`solver.ocp.casadi_cache.write_pending`; a walk's take 1.4-1.9 s, which its
    therapist no longer waits for)."""
    from solver.ocp.casadi_cache import write_pending

    write_pending()


def warm_up() -> None:
    """What a worker's first job would otherwise build, built before it polls: the solver's
    imports (Pinocchio, Crocoddyl, CasADi, MuJoCo, matplotlib) and the default model's hybrid
    model (its symbolic build and compiled cycle), which every problem's actuator check and
    every validation use. A wearer's model is built at its first job, as before.

    A fresh process's first walk took 9.4-9.6 s without it and 3.8-5.4 s after it, its first
    sit 6.0 and 0.5 s (docs/service.md, "Job queue"); called by
    :class:`server.queue.worker.Worker` when this module is its runner.
    """
    from solver.hybrid import shared_hybrid_model, shared_kinematic_model
    from solver.model import build_model
    from solver.ocp import solve  # noqa: F401  (Crocoddyl, CasADi, the validation's MuJoCo)
    from solver.trajectory.plots import downsample  # noqa: F401  (matplotlib)

    exo = build_model(None)
    shared_kinematic_model(exo)
    shared_hybrid_model(exo)
