"""Independent <-> actuator maps, actuator Jacobian and actuation-space inverse dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from solver.hybrid import (
    HybridModel,
    actuation_inverse_dynamics,
    actuation_inverse_dynamics_fixed,
)


def test_round_trip_actuator_independent_actuator(hybrid: HybridModel, samples: np.ndarray) -> None:
    """From a guess 0.002 (m or rad, rms) off: the supervisor has its last measured state."""
    rng = np.random.default_rng(6)
    lower, upper = hybrid.independent_limits
    worst_y, worst_a = 0.0, 0.0
    for y in samples:
        act = hybrid.actuator_positions(y)
        guess = np.clip(y + rng.normal(scale=0.002, size=20), lower, upper)
        y_back = hybrid.independent_from_actuators(act, y_guess=guess)
        worst_y = max(worst_y, np.abs(y_back - y).max())
        worst_a = max(worst_a, np.abs(hybrid.actuator_positions(y_back) - act).max())
    assert worst_y < 1e-9
    assert worst_a < 1e-9


def test_actuator_jacobian_matches_finite_differences(
    hybrid: HybridModel, samples: np.ndarray
) -> None:
    step = 1e-6
    for y in samples[:50]:
        J = hybrid.actuator_jacobian(y)
        fd = np.array(
            [
                (hybrid.actuator_positions(y + step * e) - hybrid.actuator_positions(y - step * e))
                / (2 * step)
                for e in np.eye(20)
            ]
        ).T
        assert np.abs(J - fd).max() < 1e-6
        yd = np.linspace(-1, 1, 20)
        assert np.allclose(hybrid.actuator_velocities(y, yd), J @ yd, atol=1e-12)


def test_virtual_power_balance(hybrid: HybridModel, resolved: list[tuple]) -> None:
    """u . qd_act = tau_y . yd = tau_q . qd, with tau_q from Pinocchio's own RNEA."""
    rng = np.random.default_rng(5)
    data = hybrid.model.createData()
    worst = 0.0
    for y, yd, ydd, *_ in resolved:
        base_q = pin.SE3ToXYZQUAT(pin.SE3.Random())
        base_v, base_a = rng.normal(size=6), rng.normal(size=6)
        wrenches = {"right_sole": rng.normal(size=6) * 100, "left_sole": rng.normal(size=6)}
        u = actuation_inverse_dynamics(hybrid, base_q, base_v, base_a, y, yd, ydd, wrenches)
        motion = hybrid.resolve(y, yd, ydd)
        act_velocity = hybrid.actuator_velocities(y, yd)
        fext = pin.StdVec_Force()
        for _ in range(hybrid.model.njoints):
            fext.append(pin.Force.Zero())
        for name, w in wrenches.items():
            frame = hybrid.model.frames[hybrid.model.getFrameId(name)]
            fext[frame.parentJoint] += frame.placement.act(pin.Force(w))
        tau = pin.rnea(
            hybrid.model,
            data,
            np.concatenate([base_q, motion.q]),
            np.concatenate([base_v, motion.qd]),
            np.concatenate([base_a, motion.qdd]),
            fext,
        )[6:]
        tree_power = tau @ motion.qd
        worst = max(
            worst,
            abs(u @ act_velocity - tree_power)
            / max(abs(tree_power), np.abs(u).max() * np.abs(act_velocity).max()),
        )
    assert worst < 1e-8


def test_fixed_base_gravity_load_is_plausible(hybrid: HybridModel) -> None:
    u = actuation_inverse_dynamics_fixed(hybrid, np.zeros(20), np.zeros(20), np.zeros(20))
    spine = u[:6]
    # the platform carries the 9.88 kg backpack: the six legs push up about its weight
    assert np.all(np.isfinite(u))
    assert 50.0 < spine.sum() < 400.0


def test_cold_start_forward_kinematics_near_design(
    hybrid: HybridModel, samples: np.ndarray
) -> None:
    """Without a guess: continuation from the design configuration, over the reachable set."""
    for y in samples[:200]:
        act = hybrid.actuator_positions(y)
        assert np.abs(hybrid.independent_from_actuators(act) - y).max() < 1e-9
