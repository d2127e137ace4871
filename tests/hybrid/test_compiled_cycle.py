"""The one-call compiled cycle gives what the per-submechanism path of main gave.

Reference (`reference_cycle.py`): CasADi's MX graph with sparse QR, one Newton step per call
repeated from Python, Pinocchio's RNEA and u = P tau. Compared to 1e-12 relative to each
quantity's magnitude (max(1, |reference|)) at 1,000 cycles along a 1 kHz trajectory (warm
starts) and at 1,000 random reachable states (cold starts, floating base, two sole wrenches).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from reference_cycle import ReferenceCycle

from solver.hybrid import (
    HybridModel,
    InvalidInput,
    LoopClosureError,
    actuation_inverse_dynamics,
    actuation_inverse_dynamics_details,
    actuation_inverse_dynamics_fixed,
    build,
)

TOLERANCE = 1e-12
WRENCHES = {
    "right_sole": np.array([3.0, -2.0, 170.0, 1.0, 2.0, 0.5]),
    "left_sole": np.array([0.0, 1.0, 165.0, -0.5, 0.0, 0.2]),
}


@pytest.fixture(scope="module")
def reference(hybrid: HybridModel) -> ReferenceCycle:
    return ReferenceCycle(hybrid)


def _trajectory(hybrid: HybridModel, samples: np.ndarray, cycles: int) -> tuple[np.ndarray, ...]:
    """A smooth 1 kHz motion about a reachable sample (bench/hybrid_cycle.py's shape)."""
    lower, upper = hybrid.independent_limits
    amplitude = 0.15 * (upper - lower)
    omega = 2 * np.pi * np.linspace(0.2, 0.7, 20)
    t = np.arange(cycles)[:, None] / 1000.0
    centre = samples[0] * 0.3
    y = centre + amplitude * np.sin(omega * t)
    return y, amplitude * omega * np.cos(omega * t), -amplitude * omega**2 * np.sin(omega * t)


def _worst(hybrid: HybridModel, out: dict[str, np.ndarray], tau: np.ndarray) -> dict[str, float]:
    """Largest difference per quantity, relative to max(1, |reference|)."""
    f = hybrid.cycle.f
    new = {key: f[key] for key in ("q", "qd", "qdd", "act", "spine_mode")}
    new.update(G=hybrid.last_G, P=hybrid.last_P, tau=f["tau"], u=f["u"], tau_y=f["tau_y"])
    old = dict(out, tau=tau, u=out["P"] @ tau[6:], tau_y=out["G"].T @ tau[6:])
    return {
        key: float(np.abs(new[key] - old[key]).max() / max(1.0, np.abs(old[key]).max()))
        for key in new
    }


def test_along_a_trajectory_the_cycle_matches_the_reference(
    hybrid: HybridModel, reference: ReferenceCycle, samples: np.ndarray
) -> None:
    y, yd, ydd = _trajectory(hybrid, samples, 1000)
    worst: dict[str, float] = {}
    for k in range(len(y)):
        u = actuation_inverse_dynamics_fixed(hybrid, y[k], yd[k], ydd[k])
        out, tau = reference.forces(y[k], yd[k], ydd[k])
        assert np.array_equal(u, hybrid.cycle.f["u"])
        for key, value in _worst(hybrid, out, tau).items():
            worst[key] = max(worst.get(key, 0.0), value)
    assert max(worst.values()) < TOLERANCE, worst
    assert hybrid.last_iterations == 1  # warm started: one Newton step per cycle


def test_at_random_states_the_floating_base_cycle_matches_the_reference(
    hybrid: HybridModel, reference: ReferenceCycle, samples: np.ndarray
) -> None:
    rng = np.random.default_rng(12)
    worst: dict[str, float] = {}
    for y in samples:
        quaternion = rng.normal(size=4)
        base = (
            np.concatenate([rng.normal(size=3), quaternion / np.linalg.norm(quaternion)]),
            rng.normal(size=6),
            rng.normal(size=6),
        )
        yd, ydd = rng.normal(size=20), rng.normal(size=20)
        details = actuation_inverse_dynamics_details(hybrid, *base, y, yd, ydd, WRENCHES)
        out, tau = reference.forces(y, yd, ydd, base, WRENCHES)
        assert np.array_equal(details.u, hybrid.cycle.f["u"])
        for key, value in _worst(hybrid, out, tau).items():
            worst[key] = max(worst.get(key, 0.0), value)
    assert max(worst.values()) < TOLERANCE, worst


def test_lists_take_the_checked_path_to_the_same_forces(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    fast = actuation_inverse_dynamics(
        hybrid, np.array([0, 0, 0.9, 0, 0, 0, 1.0]), np.zeros(6), np.zeros(6), y, y, y, WRENCHES
    )
    checked = actuation_inverse_dynamics(
        hybrid,
        [0, 0, 0.9, 0, 0, 0, 1],
        [0] * 6,
        [0] * 6,
        [0.0] * 20,
        y,
        y,
        {name: list(w) for name, w in WRENCHES.items()},
    )
    assert np.abs(fast - checked).max() <= TOLERANCE * np.abs(fast).max()


def test_nan_in_the_fast_path_names_the_input(hybrid: HybridModel) -> None:
    y, bad = np.zeros(20), np.zeros(20)
    bad[4] = np.nan
    with pytest.raises(InvalidInput, match=r"^ydd: holds NaN or infinite values$"):
        actuation_inverse_dynamics_fixed(hybrid, y, y, bad)
    base = (np.array([0, 0, 0.9, 0, 0, 0, 1.0]), np.zeros(6), np.zeros(6))
    wrenches = dict(WRENCHES, left_sole=np.array([0, 0, np.inf, 0, 0, 0]))
    with pytest.raises(
        InvalidInput, match=r"^contact_wrenches\['left_sole'\]: holds NaN or infinite values$"
    ):
        actuation_inverse_dynamics(hybrid, *base, y, y, y, wrenches)
    with pytest.raises(InvalidInput, match=r"^base_q: the quaternion \(x, y, z, w\) must have"):
        actuation_inverse_dynamics(hybrid, np.zeros(7), np.zeros(6), np.zeros(6), y, y, y)


def test_a_loop_that_cannot_close_is_a_typed_error_and_restarts_cold(
    hybrid: HybridModel,
) -> None:
    """Non-finite Newton (a NaN design pose as the start) -> LoopClosureError from the C."""
    design = hybrid.cycle.f["q_design"].copy()
    y = np.zeros(20)
    y[6] = 0.3  # far from the last solution: a cold start from the design pose
    hybrid.resolve(np.zeros(20))
    hybrid.cycle.f["q_design"][:] = np.nan
    try:
        with pytest.raises(
            LoopClosureError, match=r"^loop closure of S2_right_hip failed: residual nan m after 1"
        ):
            hybrid.resolve(y)
    finally:
        hybrid.cycle.f["q_design"][:] = design
    assert np.isinf(hybrid.cycle.f["y_warm"]).all()  # the failure does not seed the next call
    hybrid.resolve(y)
    assert hybrid.cycle.f["residual"].max() <= 1e-12


def test_along_a_trajectory_every_K_u_takes_the_sparse_elimination(
    hybrid: HybridModel, samples: np.ndarray
) -> None:
    """The fixed-pattern LU's pivots pass the threshold test: no dense fallback."""
    y, yd, ydd = _trajectory(hybrid, samples, 300)
    hybrid.cycle.f["lu_fallbacks"][0] = 0.0
    for k in range(len(y)):
        actuation_inverse_dynamics_fixed(hybrid, y[k], yd[k], ydd[k])
    assert hybrid.cycle.f["lu_fallbacks"][0] == 0.0


def test_the_dense_fallback_matches_the_reference(
    hybrid: HybridModel,
    samples: np.ndarray,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    """A pivot ratio above 1 fails every pivot: each K_u is then factorised by the dense LU."""
    monkeypatch.setitem(build.CYCLE_CONSTANTS, "HY_PIVOT_RATIO", 2.0)
    dense = build.build_hybrid_model(hybrid.exo, tmp_path)
    reference = ReferenceCycle(dense)
    y, yd, ydd = _trajectory(dense, samples, 100)
    dense.cycle.f["lu_fallbacks"][0] = 0.0
    worst: dict[str, float] = {}
    for k in range(len(y)):
        actuation_inverse_dynamics_fixed(dense, y[k], yd[k], ydd[k])
        out, tau = reference.forces(y[k], yd[k], ydd[k])
        for key, value in _worst(dense, out, tau).items():
            worst[key] = max(worst.get(key, 0.0), value)
    assert max(worst.values()) < TOLERANCE, worst
    # 6 numerical submechanisms: a factorisation per Newton step and one at the solution
    assert dense.cycle.f["lu_fallbacks"][0] >= 6 * 2 * len(y)
