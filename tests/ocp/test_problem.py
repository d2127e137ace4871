"""Problem building: targets, reference postures, and infeasible requests naming the limit."""

from __future__ import annotations

import numpy as np
import pytest
from solved import exo, problem

from solver.errors import Infeasible
from solver.model import posture
from solver.ocp import SitParams, WalkParams, build_sit_problem, build_walk_problem


def test_sit_target_lowers_the_com_by_the_drop() -> None:
    sit = problem("sit")
    com0 = exo().com_m(posture(exo(), "standing"))
    np.testing.assert_allclose(sit.phases[0].com_target_m, com0 - [0, 0, 0.06], atol=1e-12)
    reached = exo().com_m(sit.phases[0].posture_target)
    np.testing.assert_allclose(reached, sit.phases[0].com_target_m, atol=2e-3)


def test_walk_targets_advance_each_foot_by_its_steps() -> None:
    walk = problem("walk")
    advance = walk.targets()["sole_advance_m"]
    np.testing.assert_allclose(advance["left_sole"], [0.2, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(advance["right_sole"], [0.2, 0.0, 0.0], atol=1e-12)
    assert walk.knots == 4 * (24 + 16) + 24


def test_com_drop_beyond_the_knee_stroke_is_infeasible() -> None:
    with pytest.raises(Infeasible) as caught:
        build_sit_problem(exo(), SitParams(com_drop_m=0.3))
    assert "knee range [-0.064, 0.09] m (Table II)" in caught.value.limit
    assert "CoM drop 0.3 m" in caught.value.detail


def test_step_longer_than_the_leg_allows_is_infeasible() -> None:
    with pytest.raises(Infeasible) as caught:
        build_walk_problem(exo(), WalkParams(step_length_m=0.8))
    assert "(Table II)" in caught.value.limit
    assert "step length 0.8 m" in caught.value.detail
    assert str(caught.value).startswith("infeasible: ")
