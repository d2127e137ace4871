"""Tree-abstraction model of the Recupera-Reha exoskeleton (paper Sec. II-D).

``build_model()`` gives the Pinocchio model; ``posture(exo, "standing")`` a configuration;
``limits`` holds Table I (actuators) and Table II (independent-joint ranges).
"""

from solver.model.description import TOTAL_MASS_KG, Dimensions, Masses, build_description
from solver.model.errors import InvalidWearer, ModelError, UnknownPosture
from solver.model.limits import actuators, independent_joint_names, joint_range
from solver.model.postures import placed_on_floor, posture, posture_names
from solver.model.robot import BACKPACK_FRAME, SOLE_FRAMES, ExoModel, build_model
from solver.model.wearer import Wearer

__all__ = [
    "BACKPACK_FRAME",
    "SOLE_FRAMES",
    "TOTAL_MASS_KG",
    "Dimensions",
    "ExoModel",
    "InvalidWearer",
    "Masses",
    "ModelError",
    "UnknownPosture",
    "Wearer",
    "actuators",
    "build_description",
    "build_model",
    "independent_joint_names",
    "joint_range",
    "placed_on_floor",
    "posture",
    "posture_names",
]
