"""The worker's solved motions on disk: the library a Box-FDDP solve starts from (issue 15).

:class:`SolutionStore` is a directory of :class:`~solver.ocp.fddp_library.SolvedMotion`
files that every worker process of a machine shares (``solver.jobs.run_motion`` reads it
before an fddp solve and adds the solution after a converged, validated one), so that a
therapist's second walk with another step length starts from the first one's solution
(docs/ocp.md, "Warm start from a solved neighbour"). It is a cache of solves, never a
source of truth: a trajectory is what the service stores and approves, and every solve from
a neighbour is validated like a cold one.

- One file per problem: ``<kind>-<digest>.npz``, the digest of what makes two problems the
  same (motion, model identity, schedule, start state, parameters); a newer solve of the
  same problem replaces the file. Written to a temporary name and renamed into place, so a
  reader (another worker) sees the old file or the new one, never half of one.
- At most ``max_per_kind`` files per motion kind, the least recently written removed first.
- Tolerant: a file that cannot be read (another version, corrupted, removed under the
  reader's feet) is skipped and logged; a directory that cannot be written is logged and the
  solve goes on without keeping its solution. A store never fails a job.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path

from solver.cache import remove_stale_temporaries
from solver.ocp.fddp_library import (
    InvalidLibraryFile,
    SolutionLibrary,
    SolvedMotion,
    plain_params,
    schedule_of,
)
from solver.ocp.problem import Problem

log = logging.getLogger(__name__)

MAX_PER_KIND = 64  # files kept per motion kind (a walk's file is about 110 kB)


def problem_digest(kind: str, model_identity: str, schedule, x0, params: dict) -> str:
    """SHA-256 (hex, 24 digits) of what identifies a problem for the store."""
    key = json.dumps(
        {
            "kind": kind,
            "model": model_identity,
            "schedule": [[knots, list(contacts)] for knots, contacts in schedule],
            "x0": [float(v) for v in x0],
            "params": params,
        },
        sort_keys=True,
    )
    return hashlib.sha256(key.encode()).hexdigest()[:24]


class SolutionStore:
    """A directory of solved motions shared by the worker processes (module docstring)."""

    def __init__(self, directory: Path, max_per_kind: int = MAX_PER_KIND):
        if max_per_kind < 1:
            raise ValueError(f"max_per_kind must be at least 1, got {max_per_kind}")
        self.directory = Path(directory)
        self.max_per_kind = max_per_kind

    def _files(self, kind: str) -> list[Path]:
        try:
            return sorted(self.directory.glob(f"{kind}-*.npz"))
        except OSError:
            return []

    def library_for(self, problem: Problem) -> SolutionLibrary:
        """The stored solutions of ``problem``'s motion kind that can seed it (compatible:
        same model, schedule and start; or related: another wearer near this one's);
        unreadable files skipped and logged."""
        library = SolutionLibrary()
        for path in self._files(problem.kind):
            try:
                solution = SolvedMotion.load(path)
            except InvalidLibraryFile as error:
                log.warning("solution store: skipped %s", error)
                continue
            if solution.compatible(problem) or solution.related(problem):
                library.add(solution)
        return library

    def path_of(self, problem: Problem) -> Path:
        """Where the solution of ``problem`` is kept."""
        digest = problem_digest(
            problem.kind,
            problem.exo.identity,
            schedule_of(problem),
            problem.x0,
            plain_params(problem),
        )
        return self.directory / f"{problem.kind}-{digest}.npz"

    def keep(self, problem: Problem, solution: SolvedMotion) -> Path | None:
        """Write ``solution`` of ``problem`` (atomically, replacing an older solve of the same
        problem), then prune the kind to ``max_per_kind`` files; the file, or None if the
        directory could not be written (logged)."""
        path = self.path_of(problem)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            handle, temporary = tempfile.mkstemp(
                dir=self.directory, prefix=f".{path.stem}-", suffix=".tmp"
            )
            try:
                os.fchmod(handle, 0o644)  # mkstemp's 0600 would hide it from other users
                with os.fdopen(handle, "wb") as file:
                    solution.save_to(file)
                    file.flush()
                    os.fsync(file.fileno())  # the new name never points at an empty file
                os.replace(temporary, path)
            except BaseException:
                with contextlib.suppress(OSError):
                    os.unlink(temporary)
                raise
        except OSError as error:
            log.warning("solution store: could not keep %s: %s", path.name, error)
            return None
        self._prune(problem.kind)
        return path

    def _prune(self, kind: str) -> None:
        remove_stale_temporaries(self.directory, f".{kind}-*.tmp")
        stamped = []
        for path in self._files(kind):
            with contextlib.suppress(OSError):  # removed meanwhile by another worker
                stamped.append((path.stat().st_mtime_ns, path))
        stamped.sort()
        for _, path in stamped[: max(len(stamped) - self.max_per_kind, 0)]:
            with contextlib.suppress(OSError):
                path.unlink()
