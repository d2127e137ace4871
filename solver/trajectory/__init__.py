"""The motion trajectory: one type, its versioned file format and plots (its validation is
``solver.ocp.validation``)."""

from solver.trajectory.file_format import FORMAT_VERSION, from_bytes, load, save, to_bytes
from solver.trajectory.trajectory import SolverStats, Trajectory

__all__ = ["FORMAT_VERSION", "SolverStats", "Trajectory", "from_bytes", "load", "save", "to_bytes"]
