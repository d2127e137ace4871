"""Out-of-range, unreachable and malformed input gives typed errors with exact messages."""

from __future__ import annotations

import numpy as np
import pytest

from solver.hybrid import (
    ActuatorOutOfRange,
    HybridModel,
    InvalidInput,
    LoopClosureError,
    OutOfRange,
    UnknownFrame,
)


def test_independent_joint_outside_table_ii(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    y[9] = 0.1
    with pytest.raises(OutOfRange, match=r"^joint right_knee = 0\.1 is outside its Table II "
                                         r"range \[-0\.064, 0\.09\]$") as caught:
        hybrid.resolve(y)
    assert (caught.value.joint, caught.value.lower, caught.value.upper) == \
        ("right_knee", -0.064, 0.09)


def test_unreachable_configuration_names_the_actuator(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    y[2], y[5] = 0.057, 1.5  # spine up and turned: each in Table II, together beyond the stroke
    with pytest.raises(ActuatorOutOfRange, match=r"^actuator spine_actuator_\d would be at "
                                                 r"-?[0-9.]+, outside its Table I range "
                                                 r"\[0, 0\.11\]: the configuration is not "
                                                 r"reachable$"):
        hybrid.actuator_positions(y)


def test_nan_and_wrong_shape(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    y[3] = np.nan
    with pytest.raises(InvalidInput, match=r"^y: holds NaN or infinite values$"):
        hybrid.resolve(y)
    with pytest.raises(InvalidInput, match=r"^y: expected 20 values, got shape \(19,\)$"):
        hybrid.resolve(np.zeros(19))
    with pytest.raises(InvalidInput, match=r"^yd: expected 20 values"):
        hybrid.resolve(np.zeros(20), np.zeros(3))


def test_actuator_positions_outside_table_i(hybrid: HybridModel) -> None:
    act = hybrid.actuator_positions(np.zeros(20))
    act[6] = 0.5
    with pytest.raises(ActuatorOutOfRange, match=r"^actuator right_hip_motor_1 would be at "
                                                 r"0\.5, outside its Table I range "
                                                 r"\[-0\.436, 0\.436\]"):
        hybrid.independent_from_actuators(act)


def test_mechanism_that_cannot_be_assembled(hybrid: HybridModel) -> None:
    act = hybrid.actuator_positions(np.zeros(20))
    act[:6] = [0.0, 0.11, 0.0, 0.11, 0.0, 0.11]
    with pytest.raises((LoopClosureError, OutOfRange)) as caught:
        hybrid.independent_from_actuators(act, y_guess=np.zeros(20))
    if isinstance(caught.value, LoopClosureError):
        assert caught.value.submechanism == "S1_spine"
        assert "loop closure of S1_spine failed: residual" in str(caught.value)


def test_loop_closure_error_message() -> None:
    error = LoopClosureError("S2_right_hip", 3.2e-4, 30, 1e-12)
    assert str(error) == ("loop closure of S2_right_hip failed: residual 3.200e-04 m after "
                          "30 iterations (tolerance 1.0e-12 m)")


def test_unknown_contact_frame(hybrid: HybridModel) -> None:
    base = [0, 0, 0, 0, 0, 0, 1.0]
    with pytest.raises(UnknownFrame, match=r"^no frame 'right_toe' in the spanning-tree model$"):
        hybrid.actuation_inverse_dynamics(base, np.zeros(6), np.zeros(6), np.zeros(20),
                                          np.zeros(20), np.zeros(20), {"right_toe": np.zeros(6)})
