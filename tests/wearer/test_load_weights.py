"""The cost weights follow the load the soles carry; the bare robot keeps its tuned ones."""

from __future__ import annotations

import numpy as np
import pytest
from wearer_grid import problem_of, with_support

from solver.model import build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.costs import DEFAULT_WEIGHTS
from solver.ocp.problem import SINGLE_PHASE_WEIGHTS


@pytest.mark.parametrize("kind", ["sit", "stand", "walk"])
def test_the_bare_robot_plans_with_the_tuned_weights(kind: str) -> None:
    problem = build_problem(
        build_model(), parse_params(kind, {"steps": 1} if kind == "walk" else {})
    )
    assert problem.load_ratio == 1.0
    assert problem.weights is problem.tuned_weights
    assert problem.tuned_weights == (DEFAULT_WEIGHTS if kind == "walk" else SINGLE_PHASE_WEIGHTS)


def test_the_load_ratio_is_the_weight_on_the_soles_over_the_bare_robots() -> None:
    problem = with_support(problem_of(1.75, 70.0, "sit"), 0.38)
    robot_kg = problem.exo.description.masses.total_kg()  # the link masses, 34.68 kg
    assert robot_kg == pytest.approx(34.68)
    assert problem.load_ratio == pytest.approx((1.0 - 0.38) * (robot_kg + 70.0) / robot_kg)


def test_the_load_split_cost_of_a_proportional_load_is_unchanged() -> None:
    """0.5 |W_r (r dlambda)|^2 with the weights for ratio r equals the tuned cost of
    dlambda: the load split weighs against the kinematic terms as it was tuned."""
    ratio = 3.2
    scaled = DEFAULT_WEIGHTS.for_load(ratio)
    deviation = np.array([12.0, -4.0, 30.0, 1.5, -2.0, 0.3])  # [N, N, N, Nm, Nm, Nm]
    tuned_cost = 0.5 * DEFAULT_WEIGHTS.contact_wrench_scale() @ deviation**2
    assert 0.5 * scaled.contact_wrench_scale() @ (ratio * deviation) ** 2 == pytest.approx(
        tuned_cost
    )
    kinematic = {"com", "com_phase_end", "posture", "velocity", "rest", "foot", "smoothness"}
    assert all(getattr(scaled, name) == getattr(DEFAULT_WEIGHTS, name) for name in kinematic)
    assert scaled.torque == DEFAULT_WEIGHTS.torque
    with pytest.raises(ValueError, match="load ratio must be positive"):
        DEFAULT_WEIGHTS.for_load(0.0)
