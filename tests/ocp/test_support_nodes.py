"""The node where a swing starts is held to the stance sole, in the OCP and in validation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from solved import problem

from solver.ocp.casadi_stage import node_support_planes, support_planes
from solver.ocp.stages import stages
from solver.ocp.validation.report import node_support_frames


def test_last_support_interval_constrains_its_end_node_to_the_stance_sole() -> None:
    walk = problem("walk")
    stage_list = stages(walk)
    starts = [
        k
        for k in range(len(stage_list) - 1)
        if len(stage_list[k + 1].contacts) < len(stage_list[k].contacts)
    ]
    assert len(starts) == walk.params.steps
    for k in starts:
        np.testing.assert_array_equal(
            node_support_planes(walk, stage_list, k), support_planes(walk, stage_list[k + 1])
        )
        np.testing.assert_array_equal(
            node_support_planes(walk, stage_list, k - 1), support_planes(walk, stage_list[k - 1])
        )


def test_validation_uses_the_soles_of_both_neighbouring_intervals() -> None:
    both, right = [True, True], [True, False]
    traj = SimpleNamespace(
        in_contact=np.array([both, both, right, right, both]),
        knots=5,
        sole_frames=("right_sole", "left_sole"),
    )
    assert [node_support_frames(traj, node) for node in range(1, 6)] == [
        ["right_sole", "left_sole"],
        ["right_sole"],
        ["right_sole"],
        ["right_sole"],
        ["right_sole", "left_sole"],
    ]
