"""Explicit vs implicit constraints (paper Table I) over 1,000 reachable configurations."""

from __future__ import annotations

import numpy as np

from solver.hybrid import HybridModel
from solver.hybrid.reachability import actuator_image


def test_counts(hybrid: HybridModel) -> None:
    assert hybrid.counts() == {
        "spanning_tree_joints": 122,
        "constraints": 102,
        "independent": 20,
        "actuated": 20,
    }
    assert [s.constraint_count for s in hybrid.submechanisms] == [18, 18, 6, 18, 18, 6, 18]


def test_phi_of_gamma_vanishes(hybrid: HybridModel, resolved: list[tuple]) -> None:
    worst = max(np.linalg.norm(hybrid.implicit_constraints(q)[0]) for _, _, _, q, *_ in resolved)
    assert worst < 1e-9


def test_K_G_vanishes_and_K_g_equals_k(hybrid: HybridModel, resolved: list[tuple]) -> None:
    worst_KG, worst_Kg = 0.0, 0.0
    for _, yd, _, q, qd, _, G, g in resolved:
        _, K, k = hybrid.implicit_constraints(q, qd)
        worst_KG = max(worst_KG, np.abs(K @ G).max())
        worst_Kg = max(worst_Kg, np.abs(K @ g - k).max())
        assert np.allclose(qd, G @ yd, atol=1e-12)
    assert worst_KG < 1e-8
    assert worst_Kg < 1e-8


def test_G_matches_finite_differences_of_gamma(hybrid: HybridModel, resolved: list[tuple]) -> None:
    """Central differences with a 2e-5 step: the truncation error (h^2 / 6 times the third
    derivative, large where the knee's support dyad nears full extension) and the Newton
    tolerance (||phi|| < 1e-12 m, divided by h) both stay below 1e-6 (1 + |G|)."""
    step = 2e-5
    worst = 0.0
    lower, upper = (b + d for b, d in zip(hybrid.independent_limits, (step, -step), strict=True))
    for y, *_, G, _ in resolved[:100]:
        y = np.clip(y, lower, upper)
        G = hybrid.explicit_constraints(y)[1]
        columns = []
        for i in range(20):
            e = np.zeros(20)
            e[i] = step
            plus = hybrid.resolve(y + e, check_actuators=False).q
            minus = hybrid.resolve(y - e, check_actuators=False).q
            columns.append((plus - minus) / (2 * step))
        worst = max(worst, np.abs(np.array(columns).T - G).max() / (1 + np.abs(G).max()))
    assert worst < 1e-6


def test_g_matches_finite_differences_of_G(hybrid: HybridModel, resolved: list[tuple]) -> None:
    step = 1e-5
    lower, upper = (b + d for b, d in zip(hybrid.independent_limits, (1e-4, -1e-4), strict=True))
    for y, yd, *_ in resolved[:50]:
        y = np.clip(y, lower, upper)
        _, _, g = hybrid.explicit_constraints(y, yd)
        _, G_plus, _ = hybrid.explicit_constraints(y + step * yd)
        _, G_minus, _ = hybrid.explicit_constraints(y - step * yd)
        assert np.allclose((G_plus - G_minus) / (2 * step) @ yd, g, atol=1e-5)


def test_numerical_motor_angles_match_closed_form(hybrid: HybridModel, samples: np.ndarray) -> None:
    act = np.array([hybrid.actuator_positions(y) for y in samples[:200]])
    for start, sub in (
        (6, "S2_right_hip"),
        (10, "S4_right_ankle"),
        (13, "S5_left_hip"),
        (17, "S7_left_ankle"),
        (0, "S1_spine"),
    ):
        size = 6 if sub == "S1_spine" else 3
        reference = actuator_image(hybrid.exo, sub, samples[:200, start : start + size])
        assert np.abs(act[:, start : start + size] - reference).max() < 1e-9


def test_hip_and_ankle_centres_do_not_move(hybrid: HybridModel, resolved: list[tuple]) -> None:
    names = hybrid.joint_names
    translation = [
        names.index(f"{s}_{k}_t{a}")
        for s in ("right", "left")
        for k in ("hip", "ankle")
        for a in "xyz"
    ]
    assert max(np.abs(q[translation]).max() for _, _, _, q, *_ in resolved) < 1e-9
