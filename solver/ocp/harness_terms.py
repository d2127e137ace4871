"""The harness's generalised force as a CasADi expression, for the casadi transcription.

tau_h(q) = d/d(delta) sum_i F_i z_i(q (+) delta) at delta = 0, z_i the height of harness
attachment i (:mod:`solver.model.harness`): the generalised force of a constant vertical
world force is the gradient of its work. Checked against ``Harness.generalized_force``
(Pinocchio) in tests/wearer.
"""

from __future__ import annotations

import casadi as ca

from solver.model import ExoModel
from solver.model.harness import Harness
from solver.symbolic import frame_placement_function, integrate_function


def harness_force(exo: ExoModel, harness: Harness, q: ca.SX) -> ca.SX:
    """tau_h(q) (nv) as an SX expression of the configuration q (nq)."""
    nv = exo.model.nv
    if not harness.attachments:
        return ca.SX.zeros(nv, 1)
    delta = ca.SX.sym("delta", nv)
    moved = integrate_function(exo.model)(q, delta)
    work = 0
    for attachment in harness.attachments:
        rotation, position = frame_placement_function(exo.model, attachment.link)(moved)
        work += attachment.force_n * (position[2] + rotation[2, :] @ ca.DM(attachment.point_m))
    return ca.substitute(ca.gradient(work, delta), delta, ca.DM.zeros(nv, 1))
