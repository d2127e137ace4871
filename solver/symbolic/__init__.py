"""CasADi symbolic kinematics and dynamics built from a `pinocchio.Model` (our own spatial
algebra, Featherstone style; PyPI's ``pin`` has no ``pinocchio.casadi``).

Each ``*_function(model, ...)`` builds one `casadi.Function` (SX by default, ``symbol=ca.MX``
optional) that matches the named Pinocchio routine and accepts numeric or symbolic inputs.
Build once, call many times (or ``.map(N)`` over the knots of a problem).
Conventions (Pinocchio's): ``q = [p; quat (x, y, z, w); joints]``, free-flyer velocity in
the base frame, motions ``[v; w]`` and forces ``[f; n]`` (linear first). See
docs/symbolic-dynamics.md.
"""

from solver.symbolic.configuration import (
    difference_function,
    integrate_function,
    neutral_configuration,
)
from solver.symbolic.contact_dynamics import (
    Actuation,
    FrameContact,
    contact_dynamics,
    contact_dynamics_function,
    contact_residuals,
    contact_residuals_function,
)
from solver.symbolic.dynamics import (
    crba,
    forward_dynamics,
    forward_dynamics_function,
    generalized_gravity,
    gravity_function,
    mass_matrix_function,
    nonlinear_effects,
    nonlinear_effects_function,
    rnea,
    rnea_function,
)
from solver.symbolic.errors import (
    InvalidContactError,
    SymbolicModelError,
    UnknownActuationError,
    UnknownFrameError,
    UnknownReferenceFrameError,
    UnsupportedJointError,
)
from solver.symbolic.joints import SUPPORTED_JOINT_TYPES, KinematicTree, read_tree
from solver.symbolic.kinematics import (
    center_of_mass_function,
    forward_kinematics,
    frame_acceleration_function,
    frame_jacobian_function,
    frame_placement_function,
    frame_placements_function,
    frame_velocity_function,
    joint_placements_function,
    total_mass,
)

__all__ = [
    "SUPPORTED_JOINT_TYPES",
    "Actuation",
    "FrameContact",
    "InvalidContactError",
    "KinematicTree",
    "SymbolicModelError",
    "UnknownActuationError",
    "UnknownFrameError",
    "UnknownReferenceFrameError",
    "UnsupportedJointError",
    "center_of_mass_function",
    "contact_dynamics",
    "contact_dynamics_function",
    "contact_residuals",
    "contact_residuals_function",
    "crba",
    "difference_function",
    "forward_dynamics",
    "forward_dynamics_function",
    "forward_kinematics",
    "frame_acceleration_function",
    "frame_jacobian_function",
    "frame_placement_function",
    "frame_placements_function",
    "frame_velocity_function",
    "generalized_gravity",
    "gravity_function",
    "integrate_function",
    "joint_placements_function",
    "mass_matrix_function",
    "neutral_configuration",
    "nonlinear_effects",
    "nonlinear_effects_function",
    "read_tree",
    "rnea",
    "rnea_function",
    "total_mass",
]
