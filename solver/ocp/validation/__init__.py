"""Validation of a solved motion: every check a trajectory must pass before it may be
approved (limits, start pose, targets, balance margins, smoothness, actuator space through
the hybrid model, and the forward simulation). It lives with the OCP because it checks a
solution against its problem's own parameters (``solver.ocp.params``, the load-transfer
and force-distribution rules); ``solver.ocp.solve`` attaches its report to every trajectory.
"""

from solver.ocp.validation.report import node_support_frames, validate

__all__ = ["node_support_frames", "validate"]
