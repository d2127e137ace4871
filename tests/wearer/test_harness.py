"""The harness force: its size, its split, and three independent computations of it."""

from __future__ import annotations

import casadi as ca
import crocoddyl
import numpy as np
import pinocchio as pin
import pytest
from wearer_grid import exo_of

from solver.model import posture
from solver.model.harness import GRAVITY_M_S2, Harness, HarnessForce
from solver.ocp.fddp_models import HarnessActuation
from solver.ocp.harness_terms import harness_force


@pytest.fixture(scope="module")
def exo():
    return exo_of(1.75, 70.0)


def _moved(exo, seed: int) -> np.ndarray:
    """A sitting posture with every joint and the base orientation moved a little."""
    rng = np.random.default_rng(seed)
    dq = np.concatenate([np.zeros(3), rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.05, 0.05, 20)])
    return pin.integrate(exo.model, posture(exo, "sitting"), dq)


def test_the_harness_lifts_its_fraction_of_the_whole_weight(exo) -> None:
    harness = Harness.of(exo, 0.3)
    assert harness.force_n == pytest.approx(0.3 * exo.total_mass_kg() * GRAVITY_M_S2)
    pelvis, trunk = harness.attachments
    # The trunk vest lifts 30 % of the upper body (backpack and the wearer's trunk, head, arms).
    model, data = exo.model, exo.model.createData()
    pin.computeSubtreeMasses(model, data)
    upper = data.mass[model.frames[exo.frame_id("backpack_link")].parentJoint]
    assert trunk.force_n == pytest.approx(0.3 * upper * GRAVITY_M_S2)
    assert pelvis.link == "pelvis" and trunk.link == "backpack_link"
    assert Harness.of(exo, 0.0).attachments == ()


def test_standing_the_harness_acts_above_the_centre_of_mass(exo) -> None:
    """The net support passes through the standing CoM: the soles keep their CoP."""
    q = posture(exo, "standing")
    harness = Harness.of(exo, 0.4)
    moment = np.zeros(3)
    com = exo.com_m(q)
    for attachment in harness.attachments:
        point = exo.frame_placement(q, attachment.link).act(attachment.point_m)
        moment += np.cross(point - com, [0.0, 0.0, attachment.force_n])
    assert np.abs(moment).max() < 1e-9


@pytest.mark.parametrize("seed", [0, 1])
def test_generalised_force_is_j_transpose_f_in_pinocchio_and_casadi(exo, seed: int) -> None:
    q = _moved(exo, seed)
    harness = Harness.of(exo, 0.35)
    model, data = exo.model, exo.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    expected = np.zeros(model.nv)
    for attachment in harness.attachments:
        frame = exo.frame_id(attachment.link)
        point = data.oMf[frame].act(attachment.point_m)
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        lever = point - data.oMf[frame].translation
        jacobian_point = (
            jacobian
            - pin.skew(lever)
            @ pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[3:]
        )
        expected += jacobian_point.T @ np.array([0.0, 0.0, attachment.force_n])
    assert np.allclose(harness.generalized_force(exo, q), expected, atol=1e-9)
    symbol = ca.SX.sym("q", model.nq)
    function = ca.Function("harness", [symbol], [harness_force(exo, harness, symbol)])
    assert np.allclose(np.array(function(q)).ravel(), expected, atol=1e-9)
    assert np.abs(expected[12:]).max() == 0.0  # the legs carry none of it directly


def test_the_fddp_derivative_matches_finite_differences(exo) -> None:
    q = _moved(exo, 2)
    harness = Harness.of(exo, 0.35)
    model = harness.point_mass_model(exo)
    derivative = pin.computeGeneralizedGravityDerivatives(model, model.createData(), q)
    step = 1e-6
    columns = []
    for direction in np.eye(exo.model.nv):
        plus = harness.generalized_force(exo, pin.integrate(exo.model, q, step * direction))
        minus = harness.generalized_force(exo, pin.integrate(exo.model, q, -step * direction))
        columns.append((plus - minus) / (2 * step))
    assert np.allclose(derivative, np.column_stack(columns), atol=1e-5)


@pytest.mark.parametrize("seed", [3, 4])
def test_the_chain_force_is_the_whole_point_mass_models(exo, seed: int) -> None:
    """HarnessForce works on the floating base and the spine only; its force and derivative,
    scattered into the whole nv, are Pinocchio's on the whole point-mass model, and the
    legs' rows and columns of the whole model's are zero (what it leaves out)."""
    q = _moved(exo, seed)
    harness = Harness.of(exo, 0.35)
    chain = HarnessForce(exo, harness)
    model = harness.point_mass_model(exo)
    data = model.createData()
    assert chain.model.nq == 13 and chain.model.nv == 12  # base and the six spine joints
    assert np.array_equal(chain.force(q), pin.computeGeneralizedGravity(model, data, q))
    whole = pin.computeGeneralizedGravityDerivatives(model, data, q).copy()
    derivative = np.zeros_like(whole)
    derivative[chain.block] = chain.chain_derivative(q)
    assert np.array_equal(derivative, whole)
    assert np.abs(whole[12:]).max() == 0.0 and np.abs(whole[:, 12:]).max() == 0.0
    with pytest.raises(ValueError, match="no support"):
        HarnessForce(exo, Harness.of(exo, 0.0))


def test_the_fddp_actuation_adds_the_harness_force_and_its_derivative(exo) -> None:
    """HarnessActuation's data after Crocoddyl's calc and calcDiff: tau = [0; u] + tau_h,
    dtau_dx = [d tau_h / dq, 0] and dtau_du the joint selection (set once, by its
    createData), against the whole point-mass model."""
    harness = Harness.of(exo, 0.35)
    state = crocoddyl.StateMultibody(exo.model)
    actuation = HarnessActuation(state, exo, harness)
    data = actuation.createData()
    model = harness.point_mass_model(exo)
    pin_data = model.createData()
    rng = np.random.default_rng(5)
    for seed in (6, 7):
        q = _moved(exo, seed)
        x = np.concatenate([q, rng.normal(size=exo.model.nv)])
        u = rng.normal(size=actuation.nu)
        actuation.calc(data, x, u)
        actuation.calcDiff(data, x, u)
        tau = pin.computeGeneralizedGravity(model, pin_data, q).copy()
        tau[6:] += u
        assert np.allclose(data.tau, tau, rtol=0.0, atol=1e-12)
        dtau_dx = np.zeros((exo.model.nv, 2 * exo.model.nv))
        dtau_dx[:, : exo.model.nv] = pin.computeGeneralizedGravityDerivatives(model, pin_data, q)
        assert np.array_equal(data.dtau_dx, dtau_dx)
        assert np.array_equal(data.dtau_du, np.vstack([np.zeros((6, 20)), np.eye(20)]))
        actuation.commands(data, x, data.tau)
        assert np.allclose(data.u, u, rtol=0.0, atol=1e-12)


def test_each_wearer_gets_their_own_harness_from_the_memo(exo) -> None:
    """Harness.of memoises the whole-weight attachments per model identity: interleaved
    wearers each get theirs (forces of their own weight, points above their own CoMs)."""
    other = exo_of(1.50, 45.0)
    for model in (exo, other, exo, other):
        harness = Harness.of(model, 0.4)
        assert harness.force_n == pytest.approx(0.4 * model.total_mass_kg() * GRAVITY_M_S2)
    points = [a.point_m for a in Harness.of(exo, 0.4).attachments]
    assert not np.allclose(points[0], Harness.of(other, 0.4).attachments[0].point_m)
    assert Harness.of(exo, 0.2).attachments[0].point_m is points[0]  # from the memo
