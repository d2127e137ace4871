"""The acceleration weight per interval (solver.ocp.smoothness): plain by default, raised
smoothly around each contact switch when switch_smoothness is set."""

from __future__ import annotations

from dataclasses import replace

import pytest

from solver.ocp.costs import DEFAULT_WEIGHTS
from solver.ocp.smoothness import acceleration_weights, switch_times_s

DT = 0.05
# double support, the right sole lifts at node 10, lands at node 20
CONTACTS = (
    [("left_sole", "right_sole")] * 10 + [("left_sole",)] * 10 + [("right_sole", "left_sole")] * 10
)


def test_switches_are_the_nodes_where_the_contact_set_changes() -> None:
    assert switch_times_s(CONTACTS, DT) == pytest.approx([0.5, 1.0])  # order within a set ignored


def test_by_default_every_interval_has_the_plain_weight() -> None:
    assert DEFAULT_WEIGHTS.switch_smoothness == 0.0
    weights = acceleration_weights(CONTACTS, DT, DEFAULT_WEIGHTS)
    assert weights == [DEFAULT_WEIGHTS.smoothness] * len(CONTACTS)


def test_the_raised_weight_peaks_at_a_switch_and_fades_over_its_window() -> None:
    raised = replace(DEFAULT_WEIGHTS, switch_smoothness=300.0, switch_window_s=0.15)
    weights = acceleration_weights(CONTACTS, DT, raised)
    plain = raised.smoothness
    # intervals 9 and 10 sit 0.025 s either side of the lift-off at 0.5 s: raised alike
    assert weights[9] == pytest.approx(weights[10]) and weights[9] > plain + 200
    # farther from the switch, less; beyond the window (0.15 s), the plain weight
    assert weights[8] < weights[9] and weights[7] < weights[8]
    assert weights[5] == plain and weights[14] == plain
    assert all(plain <= w <= plain + 300.0 for w in weights)
