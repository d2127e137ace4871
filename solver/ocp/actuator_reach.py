"""Actuator-space reachability of a reference posture against paper Table I.

A posture can keep every independent joint inside its Table II range and still need an
actuator past its Table I stroke (the spine's Stewart platform, the knee linkage). The full
hybrid model (``solver.hybrid``) maps the independent joints y = q[7:] to the 20 actuator
positions and refuses such a configuration with ``ActuatorOutOfRange``; here that refusal
becomes :class:`~solver.errors.Infeasible` naming the actuator.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from solver.errors import Infeasible
from solver.hybrid import ActuatorOutOfRange, shared_kinematic_model
from solver.model import ExoModel


def check_actuator_reach(exo: ExoModel, q: NDArray[np.float64], what: str) -> None:
    """Raise Infeasible naming the Table I actuator if posture ``q`` (nq) is out of its stroke.

    ``what`` describes the requested motion and posture for the message.
    """
    try:
        shared_kinematic_model(exo).actuator_positions(np.asarray(q[7:], dtype=float))
    except ActuatorOutOfRange as error:
        raise Infeasible(
            f"{error.actuator} range [{error.lower:g}, {error.upper:g}] (Table I)",
            f"{what}: the reference posture needs {error.actuator} "
            f"at {error.value:.4g}, outside its stroke",
        ) from error
