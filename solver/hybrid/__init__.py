"""Full series-parallel hybrid model of the exoskeleton (paper Sec. II-A to II-C).

``build_hybrid_model()`` (or the process's shared copy, ``shared_hybrid_model(exo)``) gives a
`HybridModel`: ``resolve(y, yd, ydd)`` (q = gamma(y), qd = G yd, qdd = G ydd + g in the joint
order of spanning_tree.urdf), actuator positions, velocities and Jacobian and forward
kinematics from actuator positions; ``actuation_inverse_dynamics(hybrid, ...)`` gives the
actuator forces; ``export_model`` writes the URDFs and closures.yaml. docs/hybrid-model.md
has the topology, the counts and the design reasoning.
"""

from solver.hybrid.actuation_dynamics import (
    ActuationForces,
    actuation_inverse_dynamics,
    actuation_inverse_dynamics_details,
    actuation_inverse_dynamics_fixed,
)
from solver.hybrid.build import (
    SHARED_MODEL_LOCK,
    build_hybrid_model,
    shared_hybrid_model,
    shared_kinematic_model,
)
from solver.hybrid.errors import (
    ActuatorOutOfRange,
    AssemblyModeError,
    CompilationError,
    HybridModelError,
    InvalidInput,
    LoopClosureError,
    NearSingularity,
    OutOfRange,
    UnknownFrame,
)
from solver.hybrid.export import closures, export_model
from solver.hybrid.hybrid_model import HybridModel, Resolution
from solver.hybrid.reachability import reachable_share, sample_reachable

__all__ = [
    "SHARED_MODEL_LOCK",
    "ActuationForces",
    "ActuatorOutOfRange",
    "AssemblyModeError",
    "CompilationError",
    "HybridModel",
    "HybridModelError",
    "InvalidInput",
    "LoopClosureError",
    "NearSingularity",
    "OutOfRange",
    "Resolution",
    "UnknownFrame",
    "actuation_inverse_dynamics",
    "actuation_inverse_dynamics_details",
    "actuation_inverse_dynamics_fixed",
    "build_hybrid_model",
    "closures",
    "export_model",
    "reachable_share",
    "sample_reachable",
    "shared_hybrid_model",
    "shared_kinematic_model",
]
