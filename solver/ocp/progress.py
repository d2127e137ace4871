"""Per-iteration progress report of a solve (feeds the job queue and the console)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Progress:
    """iteration (1-based); cost: objective; feasibility: dynamics/constraint violation;
    fraction: iteration / iteration budget, an upper bound on the work done, or None."""

    iteration: int
    cost: float
    feasibility: float
    fraction: float | None

    def to_dict(self) -> dict[str, float | int | None]:
        """The ``on_progress`` payload of :func:`solver.jobs.run_motion`."""
        return {
            "iteration": self.iteration,
            "cost": self.cost,
            "feasibility": self.feasibility,
            "fraction": self.fraction,
        }
