"""The casadi backend's fddp warm start and its cancellation points.

The warm start is a full Box-FDDP solve: its iterations are reported to the caller's
``on_iteration`` with fractions scaled into [0, WARM_START_SHARE], and it is not validated
(only the casadi solution is). Between the build steps (warm start, transcription, nlpsol)
``should_cancel`` is polled, so a job can be stopped before IPOPT's first iteration.
"""

from __future__ import annotations

from collections.abc import Callable

from solver.errors import JobCancelled
from solver.ocp.fddp_backend import fddp_trajectory
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.trajectory import Trajectory

# Share of a casadi job's progress given to the warm start (fddp is about a tenth of the
# casadi solve time on the default motions, docs/ocp.md).
WARM_START_SHARE = 0.1


def check_cancel(should_cancel: Callable[[], bool] | None, iteration: int = 0) -> None:
    """Raise JobCancelled(iteration) if the caller asked to stop."""
    if should_cancel is not None and should_cancel():
        raise JobCancelled(iteration)


def fddp_warm_start(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None,
    should_cancel: Callable[[], bool] | None,
    library: SolutionLibrary | None = None,
) -> Trajectory:
    """The unvalidated fddp solution (from ``library``'s nearest solution where it has
    one), its progress scaled into [0, WARM_START_SHARE]."""

    def scaled(progress: Progress) -> None:
        if on_iteration is not None:
            fraction = None if progress.fraction is None else WARM_START_SHARE * progress.fraction
            on_iteration(
                Progress(progress.iteration, progress.cost, progress.feasibility, fraction)
            )

    return fddp_trajectory(problem, scaled, should_cancel, library=library)
