"""Solved motions kept for warm starts: the nearest one seeds a new Box-FDDP solve (issue 15).

A :class:`SolvedMotion` is one converged solve (states, torques, cost) with what a later
solve needs to reuse it without rebuilding its problem: the motion, the model's identity
(wearer included), the phase schedule, the start state, the parameters and, per knot, the
swing-sole targets of its stages (:mod:`solver.ocp.fddp_transfer` moves the soles by how far
those differ). A :class:`SolutionLibrary` is an in-memory list of them, saved to and loaded
from a directory of ``.npz`` files; ``nearest(problem)`` returns the compatible entry (same
motion, model and schedule, a start nearby) whose parameters and start differ least. Who
fills it is the caller's business: the solver never adds to a library by itself.

A solve of the same motion for another wearer of the same exoskeleton geometry is
``related`` when the two wearers are near (``RELATED_HEIGHT_M``, ``RELATED_WEIGHT_SHARE``):
its states fit the new problem's knots (every wearer stands in the same joint configuration)
and its torques, scaled by the ratio of the weights the joints carry, start the new solve
(``nearest_related``; docs/ocp.md, "A stored walk of another wearer as the start").
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from solver.errors import SolverError
from solver.model.harness import GRAVITY_M_S2
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.ocp.stages import stages
from solver.trajectory import Trajectory

# A stored solve seeds a problem whose start state lies within this of its own (largest
# |x0 - x0'| [m, rad, m/s, rad/s]): Box-FDDP closes the first gap itself. A measured start
# (the pose the robot holds after a motion) is a few mrad off its plan's; a pose 5 mm or 2 deg
# farther from a double stance is refused (solver.ocp.start), so 0.02 holds every measured
# start near a stored one and keeps a far one (whose warm solve would fail) out.
START_NEIGHBOURHOOD = 0.02
# Parameters that say where the motion starts: x0 says it too, and is what the distance weighs.
START_PARAMS = ("start", "start_joints_rad")
FILE_VERSION = 1
# Another wearer's solve is related within this difference of stature [m] and of the weight
# the joints carry (body and robot, less the harness's support) as a share of the larger:
# eight wearers up to 0.07 m and 9 % from a stored 1.75 m / 70 kg walk at 0.38 support took
# 8-18 iterations from it (1,472-3,312 knot-iterations; cold 3,588-5,842 for six of them), a
# 1.85 m / 85 kg one (0.10 m, 14 %) 19 % fewer than cold, the robot's walk without a wearer
# (47 % lighter) 36 % more (docs/ocp.md, "A stored walk of another wearer as the start")
RELATED_HEIGHT_M = 0.1
RELATED_WEIGHT_SHARE = 0.15

Schedule = tuple[tuple[int, tuple[str, ...]], ...]


class InvalidLibraryFile(SolverError):
    """A stored solution cannot be read: wrong format, other version or corrupted."""

    def __init__(self, path: Path, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"invalid solution file {path}: {reason}")


def schedule_of(problem: Problem) -> Schedule:
    """The phases' (knots, contact soles): what two problems must share to reuse a solution."""
    return tuple((phase.spec.knots, tuple(phase.spec.contacts)) for phase in problem.phases)


def swing_targets_of(problem: Problem) -> NDArray[np.float64]:
    """Per state x_k (N + 1) and sole of BOTH_FEET, its swing target [m] (the stage's
    ``foot_translation`` term; the terminal node repeats the last stage's), NaN where none."""
    problem_stages = stages(problem)
    targets = np.full((problem.knots + 1, len(BOTH_FEET), 3), np.nan)
    for k in range(problem.knots + 1):
        for term in problem_stages[min(k, problem.knots - 1)].terms:
            if term.kind == "foot_translation" and term.frame in BOTH_FEET:
                targets[k, BOTH_FEET.index(term.frame)] = term.target
    return targets


def carried_weight_n(problem: Problem) -> float:
    """The weight [N] the joints carry in ``problem``: the model's (robot and wearer), less
    the harness's share (``body_weight_support``)."""
    mass_kg = float(sum(inertia.mass for inertia in problem.exo.model.inertias))
    return mass_kg * GRAVITY_M_S2 * (1.0 - float(problem.params.body_weight_support))


def geometry_of(problem: Problem) -> str:
    """sha256 of the exoskeleton's dimensions: what two models must share for a solve of one
    to fit the other's joints and soles (a wearer changes the inertias only)."""
    return hashlib.sha256(repr(problem.exo.description.dimensions).encode()).hexdigest()


def wearer_height_of(problem: Problem) -> float | None:
    """The wearer's stature [m], None without a wearer."""
    wearer = problem.exo.wearer
    return None if wearer is None else float(wearer.height_m)


def plain_params(problem: Problem) -> dict[str, Any]:
    """The problem's parameters as JSON values (tuples as lists), as a stored record has
    them after a round trip through its file."""
    return json.loads(json.dumps(asdict(problem.params)))


@dataclass(frozen=True)
class SolvedMotion:
    """One converged solve kept for warm starts.

    xs: (N + 1, nq + nv) states; us: (N, nv - 6) joint torques [N, Nm]; cost: its Box-FDDP
    cost; swing_targets_m: (N + 1, 2, 3) :func:`swing_targets_of`; params: the motion's
    parameters as plain values (SI units, the names of :mod:`solver.ocp.params`).
    """

    kind: str
    model_identity: str
    schedule: Schedule
    x0: NDArray[np.float64]
    params: dict[str, Any]
    xs: NDArray[np.float64]
    us: NDArray[np.float64]
    cost: float
    swing_targets_m: NDArray[np.float64]
    # for a related problem (module docstring); None in a record written before they were
    carried_weight_n: float | None = None
    geometry: str | None = None
    wearer_height_m: float | None = None

    @classmethod
    def of(
        cls, problem: Problem, xs: Iterable[NDArray], us: Iterable[NDArray], cost: float
    ) -> SolvedMotion:
        """The record of a solve of ``problem``; ValueError if the sizes do not fit."""
        states, torques = np.array(list(xs), dtype=np.float64), np.array(list(us), dtype=np.float64)
        model = problem.exo.model
        expected = ((problem.knots + 1, model.nq + model.nv), (problem.knots, model.nv - 6))
        if (states.shape, torques.shape) != expected:
            raise ValueError(
                f"states {states.shape} and torques {torques.shape}; {expected} expected"
            )
        return cls(
            problem.kind,
            problem.exo.identity,
            schedule_of(problem),
            problem.x0.copy(),
            plain_params(problem),
            states,
            torques,
            float(cost),
            swing_targets_of(problem),
            carried_weight_n(problem),
            geometry_of(problem),
            wearer_height_of(problem),
        )

    @classmethod
    def of_trajectory(cls, problem: Problem, trajectory: Trajectory) -> SolvedMotion:
        """The record of a solved trajectory of ``problem`` (its q, v, tau and cost)."""
        xs = np.hstack([trajectory.q, trajectory.v])
        return cls.of(problem, xs, trajectory.tau, trajectory.stats.cost)

    def compatible(self, problem: Problem) -> bool:
        """Whether this solution can seed ``problem``: the same motion and model (wearer),
        the same schedule, a start state within ``START_NEIGHBOURHOOD`` and arrays of the
        problem's sizes (a record read from a file is checked here, not trusted)."""
        return self.model_identity == problem.exo.identity and self._fits(problem)

    def related(self, problem: Problem) -> bool:
        """Whether this solution, of another wearer, can seed ``problem``: another model of
        the same geometry, what :meth:`compatible` checks besides the model, and wearers
        within ``RELATED_HEIGHT_M`` and ``RELATED_WEIGHT_SHARE`` (a record without a
        wearer, or without these fields, is related to none)."""
        gap = self._wearer_gap(problem)
        return (
            gap is not None
            and gap[0] <= RELATED_HEIGHT_M
            and gap[1] <= RELATED_WEIGHT_SHARE
            and self.model_identity != problem.exo.identity
            and self.geometry == geometry_of(problem)
            and self._fits(problem)
        )

    def wearer_distance(self, problem: Problem) -> float:
        """How far apart the wearers are [-]: the stature difference over
        ``RELATED_HEIGHT_M`` plus the carried weights' over ``RELATED_WEIGHT_SHARE`` of the
        larger; inf where a record lacks them."""
        gap = self._wearer_gap(problem)
        if gap is None:
            return float("inf")
        return gap[0] / RELATED_HEIGHT_M + gap[1] / RELATED_WEIGHT_SHARE

    def _fits(self, problem: Problem) -> bool:
        """The same motion and schedule, arrays of the problem's sizes, a start nearby."""
        nv, n = problem.exo.model.nv, problem.knots
        return (
            self.kind == problem.kind
            and self.schedule == schedule_of(problem)
            and self.x0.shape == problem.x0.shape
            and self.xs.shape == (n + 1, problem.x0.shape[0])
            and self.us.shape == (n, nv - 6)
            and self.swing_targets_m.shape == (n + 1, len(BOTH_FEET), 3)
            and self.start_offset(problem) <= START_NEIGHBOURHOOD
        )

    def _wearer_gap(self, problem: Problem) -> tuple[float, float] | None:
        """(stature difference [m], carried weights' difference as a share of the larger),
        None where this record or the problem has no wearer (or the record no fields)."""
        height, stored_weight = wearer_height_of(problem), self.carried_weight_n
        if height is None or stored_weight is None or self.wearer_height_m is None:
            return None
        weight = carried_weight_n(problem)
        share = abs(stored_weight - weight) / max(stored_weight, weight)
        return abs(self.wearer_height_m - height), share

    def start_offset(self, problem: Problem) -> float:
        """Largest |x0 - x0'| between this solve's start state and ``problem``'s [m, rad,
        m/s, rad/s]; inf if their sizes differ."""
        if self.x0.shape != problem.x0.shape:
            return float("inf")
        return float(np.max(np.abs(self.x0 - problem.x0)))

    def distance(self, problem: Problem) -> float:
        """How far apart the problems are [-]: the sum over numeric parameters of
        |a - b| / max(|a|, |b|) (0 for equal values), plus the start offset over
        ``START_NEIGHBOURHOOD`` (the start's parameters, ``START_PARAMS``, are weighed by
        it, not compared); inf if another parameter differs."""
        total = self.start_offset(problem) / START_NEIGHBOURHOOD
        for name, value in plain_params(problem).items():
            if name in START_PARAMS:
                continue
            mine = self.params.get(name)
            numeric = isinstance(value, float) and isinstance(mine, float)
            if numeric and value != mine:
                total += abs(value - mine) / max(abs(value), abs(mine))
            elif not numeric and mine != value:
                return float("inf")
        return total

    def save(self, path: Path) -> None:
        """Write this record as one ``.npz`` file (arrays, and the rest as JSON)."""
        with open(path, "wb") as file:
            self.save_to(file)

    def save_to(self, file: BinaryIO) -> None:
        """Write this record in :meth:`save`'s format to an open binary file."""
        meta = {
            "version": FILE_VERSION,
            "kind": self.kind,
            "model_identity": self.model_identity,
            "schedule": [[knots, list(contacts)] for knots, contacts in self.schedule],
            "params": self.params,
            "cost": self.cost,
            "carried_weight_n": self.carried_weight_n,
            "geometry": self.geometry,
            "wearer_height_m": self.wearer_height_m,
        }
        np.savez(
            file,
            meta=np.array(json.dumps(meta)),
            x0=self.x0,
            xs=self.xs,
            us=self.us,
            swing_targets_m=self.swing_targets_m,
        )

    @classmethod
    def load(cls, path: Path) -> SolvedMotion:
        """Read a record written by :meth:`save`; InvalidLibraryFile if it cannot be (not
        an npz, truncated, another version, a field missing or of the wrong type)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                if not isinstance(data, np.lib.npyio.NpzFile):
                    raise ValueError("not an npz archive")
                meta = json.loads(str(data["meta"]))
                arrays = {name: np.array(data[name]) for name in ("x0", "xs", "us")}
                swing = np.array(data["swing_targets_m"])
        except Exception as error:  # any unreadable file: the format's errors are many
            raise InvalidLibraryFile(path, str(error) or type(error).__name__) from error
        for name, array in [*arrays.items(), ("swing_targets_m", swing)]:
            if array.dtype != np.float64:
                raise InvalidLibraryFile(path, f"{name} is {array.dtype}, float64 expected")
            if name != "swing_targets_m" and not np.all(np.isfinite(array)):
                raise InvalidLibraryFile(path, f"{name} is not finite")
        if not isinstance(meta, dict) or meta.get("version") != FILE_VERSION:
            version = meta.get("version") if isinstance(meta, dict) else None
            raise InvalidLibraryFile(path, f"version {version!r}, {FILE_VERSION} expected")
        try:
            schedule = tuple(
                (int(knots), tuple(str(c) for c in contacts))
                for knots, contacts in meta["schedule"]
            )
            return cls(
                str(meta["kind"]),
                str(meta["model_identity"]),
                schedule,
                arrays["x0"],
                dict(meta["params"]),
                arrays["xs"],
                arrays["us"],
                float(meta["cost"]),
                swing,
                _optional_float(meta.get("carried_weight_n")),
                None if meta.get("geometry") is None else str(meta["geometry"]),
                _optional_float(meta.get("wearer_height_m")),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise InvalidLibraryFile(path, f"bad field: {error!r}") from error


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


class SolutionLibrary:
    """Solved motions a solve may start from (:func:`solver.ocp.fddp_backend.solve_fddp`'s
    ``library``): a list in memory, optionally saved to a directory."""

    def __init__(self, solutions: Iterable[SolvedMotion] = ()):
        self.solutions: list[SolvedMotion] = list(solutions)

    def __len__(self) -> int:
        return len(self.solutions)

    def add(self, solution: SolvedMotion) -> None:
        """Keep one more solution."""
        self.solutions.append(solution)

    def nearest(self, problem: Problem) -> SolvedMotion | None:
        """The compatible solution with the least :meth:`SolvedMotion.distance` (ties: the
        first added), or None."""
        return self._least(
            (solution.distance(problem), solution)
            for solution in self.solutions
            if solution.compatible(problem)
        )

    def nearest_related(self, problem: Problem) -> SolvedMotion | None:
        """The related solution (another wearer's, :meth:`SolvedMotion.related`) with the
        least wearer distance plus parameter distance (ties: the first added), or None."""
        return self._least(
            (solution.wearer_distance(problem) + solution.distance(problem), solution)
            for solution in self.solutions
            if solution.related(problem)
        )

    @staticmethod
    def _least(scored: Iterable[tuple[float, SolvedMotion]]) -> SolvedMotion | None:
        """The solution of the least finite score (the first of equal ones), or None."""
        best: tuple[float, SolvedMotion] | None = None
        for score, solution in scored:
            if score < float("inf") and (best is None or score < best[0]):
                best = (score, solution)
        return None if best is None else best[1]

    def save(self, directory: Path) -> None:
        """Write every solution as ``directory/solution-<i>.npz`` (the directory is made)."""
        directory.mkdir(parents=True, exist_ok=True)
        for i, solution in enumerate(self.solutions):
            solution.save(directory / f"solution-{i}.npz")

    @classmethod
    def load(cls, directory: Path) -> SolutionLibrary:
        """Every ``*.npz`` of ``directory``, in name order; InvalidLibraryFile for one that
        cannot be read."""
        return cls(SolvedMotion.load(path) for path in sorted(directory.glob("*.npz")))
