"""Parameter sets: defaults, ranges and exact error messages."""

from __future__ import annotations

import numpy as np
import pytest

from solver.errors import InvalidParameters
from solver.ocp import SitParams, WalkParams, parse_params
from solver.ocp.fddp_models import CONTACT_GAINS
from solver.ocp.params import MAX_TIME_STEP_S
from solver.ocp.schedule import swinging_feet, walk_schedule


def test_defaults_parse_for_every_motion() -> None:
    for kind in ("sit", "stand", "walk"):
        assert parse_params(kind, {}).kind == kind


def test_unknown_key_is_refused_with_the_known_keys() -> None:
    with pytest.raises(InvalidParameters) as caught:
        parse_params("sit", {"com_drop": 0.05})
    assert caught.value.field == "com_drop"
    assert "known: cop_margin_m, friction_share, min_normal_force_n" in str(caught.value)
    assert "duration_s, time_step_s, com_drop_m" in str(caught.value)


def test_out_of_range_value_names_field_range_and_unit() -> None:
    with pytest.raises(InvalidParameters) as caught:
        SitParams(time_step_s=0.5)
    assert str(caught.value) == (
        "invalid parameter 'time_step_s': 0.5 s is outside [0.005, 0.05] s"
    )


@pytest.mark.parametrize("value", ["0.1", float("nan"), True])
def test_non_numbers_are_refused(value: object) -> None:
    with pytest.raises(InvalidParameters, match=r"step_length_m.*finite number"):
        WalkParams(step_length_m=value)  # type: ignore[arg-type]


def test_the_shortest_phase_at_the_coarsest_step_still_has_4_knots() -> None:
    params = WalkParams(swing_duration_s=0.2, time_step_s=0.05)
    assert walk_schedule(params)[1].knots == 4


def test_time_step_beyond_the_stable_baumgarte_loop_is_refused() -> None:
    with pytest.raises(InvalidParameters, match=r"'time_step_s': 0.1 s is outside"):
        WalkParams(time_step_s=0.1)


def test_total_knots_are_capped_naming_the_field() -> None:
    with pytest.raises(InvalidParameters) as caught:
        parse_params(
            "walk",
            {"steps": 20, "support_duration_s": 5.0, "swing_duration_s": 5.0, "time_step_s": 0.005},
        )
    assert caught.value.field == "steps"
    assert "41000 time steps" in caught.value.reason and "at most 600" in caught.value.reason
    with pytest.raises(InvalidParameters, match=r"'duration_s'.*2000 time steps"):
        SitParams(duration_s=10.0, time_step_s=0.005)


def test_baumgarte_contact_loop_is_stable_at_every_allowed_time_step() -> None:
    kp, kd = CONTACT_GAINS
    for dt in np.linspace(0.005, MAX_TIME_STEP_S, 46):
        # semi-implicit Euler of e'' = -kp e - kd e': [e, e'] -> A [e, e']
        step = np.array([[1 - kp * dt**2, dt * (1 - kd * dt)], [-kp * dt, 1 - kd * dt]])
        assert np.abs(np.linalg.eigvals(step)).max() < 1.0, dt


def test_unknown_motion() -> None:
    with pytest.raises(InvalidParameters, match="unknown motion 'jump'"):
        parse_params("jump", {})


def test_walk_schedule_alternates_support_and_swing() -> None:
    params = WalkParams(steps=4, first_foot="left")
    phases = walk_schedule(params)
    assert [p.label for p in phases] == [
        "support_1",
        "swing_1",
        "support_2",
        "swing_2",
        "support_3",
        "swing_3",
        "support_4",
        "swing_4",
        "support_final",
    ]
    assert swinging_feet(params) == ("left_sole", "right_sole", "left_sole", "right_sole")
    swing = phases[1]
    assert swing.contacts == ("right_sole",) and swing.swing_frame == "left_sole"
    assert phases[0].contacts == ("right_sole", "left_sole")
    assert phases[0].knots == 24 and swing.knots == 16


def test_none_is_refused_except_for_the_optional_rise() -> None:
    with pytest.raises(
        InvalidParameters,
        match=r"'com_drop_m': must be a finite number, "
        r"got None",
    ):
        parse_params("sit", {"com_drop_m": None})
    with pytest.raises(InvalidParameters, match="step_length_m"):
        parse_params("walk", {"step_length_m": None})
    assert parse_params("stand", {"com_rise_m": None}).com_rise_m is None
