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
    actuation_inverse_dynamics,
)


def test_independent_joint_outside_table_ii(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    y[9] = 0.1
    with pytest.raises(
        OutOfRange,
        match=r"^joint right_knee = 0\.1 is outside its Table II "
        r"range \[-0\.064, 0\.09\]$",
    ) as caught:
        hybrid.resolve(y)
    assert (caught.value.joint, caught.value.lower, caught.value.upper) == (
        "right_knee",
        -0.064,
        0.09,
    )


def test_unreachable_configuration_names_the_actuator(hybrid: HybridModel) -> None:
    y = np.zeros(20)
    y[2], y[5] = 0.057, 1.5  # spine up and turned: each in Table II, together beyond the stroke
    with pytest.raises(
        ActuatorOutOfRange,
        match=r"^actuator spine_actuator_\d would be at "
        r"-?[0-9.]+, outside its Table I range "
        r"\[0, 0\.11\]: the configuration is not "
        r"reachable$",
    ):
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
    with pytest.raises(
        ActuatorOutOfRange,
        match=r"^actuator right_hip_motor_1 would be at "
        r"0\.5, outside its Table I range "
        r"\[-0\.436, 0\.436\]",
    ):
        hybrid.independent_from_actuators(act)


def test_mechanism_that_cannot_be_assembled(hybrid: HybridModel) -> None:
    act = hybrid.actuator_positions(np.zeros(20))
    act[:6] = [0.0, 0.11, 0.0, 0.11, 0.0, 0.11]
    with pytest.raises(
        LoopClosureError,
        match=r"^loop closure of S1_spine failed: residual "
        r"[0-9.]+e-0[1-3] m after 30 iterations "
        r"\(tolerance 1\.0e-12 m\)$",
    ) as caught:
        hybrid.independent_from_actuators(act, y_guess=np.zeros(20))
    assert caught.value.submechanism == "S1_spine"
    assert caught.value.residual > 1e-3 and caught.value.iterations == 30


def test_loop_closure_error_message() -> None:
    error = LoopClosureError("S2_right_hip", 3.2e-4, 30, 1e-12)
    assert str(error) == (
        "loop closure of S2_right_hip failed: residual 3.200e-04 m after "
        "30 iterations (tolerance 1.0e-12 m)"
    )


def test_unknown_contact_frame(hybrid: HybridModel) -> None:
    base = [0, 0, 0, 0, 0, 0, 1.0]
    with pytest.raises(UnknownFrame, match=r"^no frame 'right_toe' in the spanning-tree model$"):
        actuation_inverse_dynamics(
            hybrid,
            base,
            np.zeros(6),
            np.zeros(6),
            np.zeros(20),
            np.zeros(20),
            np.zeros(20),
            {"right_toe": np.zeros(6)},
        )


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (["a"] * 20, r"^y: expected 20 real numbers, got text$"),
        (np.ones(20) * 1j, r"^y: expected 20 real numbers, got complex numbers$"),
        ([None] * 20, r"^y: expected 20 real numbers, got non-numeric values$"),
        (np.zeros((4, 5)), r"^y: expected 20 values, got shape \(4, 5\)$"),
        ([np.zeros(20)], r"^y: expected 20 values, got shape \(1, 20\)$"),
    ],
)
def test_non_numeric_or_wrongly_shaped_input(
    hybrid: HybridModel, value: object, message: str
) -> None:
    """Review: these raised ValueError/TypeError, and reshape(-1) let a (4, 5) array in."""
    with pytest.raises(InvalidInput, match=message):
        hybrid.resolve(value)


def test_wrench_keys_must_be_frame_names(hybrid: HybridModel) -> None:
    base = [0, 0, 0, 0, 0, 0, 1.0]
    with pytest.raises(
        InvalidInput,
        match=r"^contact_wrenches: frame names must be strings, "
        r"got 3$",
    ):
        actuation_inverse_dynamics(
            hybrid,
            base,
            np.zeros(6),
            np.zeros(6),
            np.zeros(20),
            np.zeros(20),
            np.zeros(20),
            {3: np.zeros(6)},
        )
    with pytest.raises(InvalidInput, match=r"^contact_wrenches: expected a mapping"):
        actuation_inverse_dynamics(
            hybrid,
            base,
            np.zeros(6),
            np.zeros(6),
            np.zeros(20),
            np.zeros(20),
            np.zeros(20),
            [np.zeros(6)],
        )


class _NaNForward:
    """Stands in for the compiled forward step: its residual comes out NaN."""

    def __init__(self, real: object) -> None:
        self.inputs = real.inputs
        self.outputs = {
            "q": real.outputs["q"].copy(),
            "residual": np.full_like(real.outputs["residual"], np.nan),
        }

    def __call__(self) -> None:
        return None


def test_nan_in_forward_kinematics_is_a_loop_closure_error(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review: NaN > tol is False, so a NaN step left the loop and surfaced as InvalidInput."""
    act = hybrid.actuator_positions(np.zeros(20))
    monkeypatch.setattr(hybrid, "_forward", _NaNForward(hybrid._forward))
    with pytest.raises(
        LoopClosureError,
        match=r"^loop closure of S1_spine failed: residual "
        r"nan m after 1 iterations",
    ):
        hybrid.independent_from_actuators(act, y_guess=np.zeros(20))
