"""The spine's assembly mode and conditioning: one test for resolution, sampling, reachability.

Both assembly modes of a Stewart platform give the same strokes; only the design one is the
built robot. resolve() and forward kinematics raise typed errors outside it or next to a
singularity, and `reachable_mask` (sampling and the reachable share) applies the same test.
Reviewer's cases: /tmp/rev/branch.py, fk.py, fk2.py (review findings 1 and 2).
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.hybrid import (
    AssemblyModeError,
    HybridModel,
    HybridModelError,
    LoopClosureError,
    NearSingularity,
)
from solver.hybrid.reachability import _box, actuator_image, reachable_mask
from solver.hybrid.spine_stewart import SPINE_MAX_CONDITION

# resolve() accepted it before: strokes inside Table I, platform in the other assembly mode
OTHER_MODE_SPINE = (-0.018, 0.136, -0.048, 0.583, 0.513, 0.141)
NEAR_SINGULAR_SPINE = (0.017, -0.036, -0.055, -0.055, -0.265, 1.504)  # condition ~2,200


def _with_spine(spine: tuple[float, ...]) -> np.ndarray:
    y = np.zeros(20)
    y[:6] = spine
    return y


def test_other_assembly_mode_is_a_typed_error(hybrid: HybridModel) -> None:
    y = _with_spine(OTHER_MODE_SPINE)
    with pytest.raises(
        AssemblyModeError,
        match=r"^S1_spine is in another assembly mode: det "
        r"of its twist Jacobian is [0-9.e+-]+, the "
        r"design mode has sign -1$",
    ) as caught:
        hybrid.resolve(y)
    assert caught.value.submechanism == "S1_spine"
    assert np.sign(caught.value.determinant) != caught.value.design_sign
    with pytest.raises(AssemblyModeError):
        hybrid.actuator_positions(y)
    assert not reachable_mask(hybrid.exo, "S1_spine", np.array([OTHER_MODE_SPINE]))[0]


def test_near_singular_pose_is_a_typed_error(hybrid: HybridModel) -> None:
    with pytest.raises(
        NearSingularity,
        match=r"^S1_spine is near a singularity: twist-"
        r"Jacobian condition number [0-9.e+]+ is above "
        r"the limit 1000$",
    ) as caught:
        hybrid.resolve(_with_spine(NEAR_SINGULAR_SPINE))
    assert caught.value.condition > caught.value.limit == SPINE_MAX_CONDITION
    assert not reachable_mask(hybrid.exo, "S1_spine", np.array([NEAR_SINGULAR_SPINE]))[0]


def test_resolve_and_reachable_mask_apply_the_same_test(hybrid: HybridModel) -> None:
    """Spine poses with strokes inside Table I, half of them rejected by the mask."""
    rng = np.random.default_rng(21)
    lower, upper = _box(list(range(6)))
    y = rng.uniform(lower, upper, size=(100_000, 6))
    act = actuator_image(hybrid.exo, "S1_spine", y)
    y = y[np.all((act >= 1e-4) & (act <= 0.11 - 1e-4), axis=1)]
    mask = reachable_mask(hybrid.exo, "S1_spine", y)
    chosen = np.concatenate([y[~mask][:150], y[mask][:150]])
    kinds = {"accepted": 0, "AssemblyModeError": 0, "NearSingularity": 0}
    for spine, expected in zip(chosen, [False] * 150 + [True] * 150, strict=True):
        try:
            hybrid.resolve(_with_spine(spine))
            kinds["accepted"] += 1
            assert expected, f"resolve accepted {spine.tolist()} that the mask rejects"
        except (AssemblyModeError, NearSingularity) as error:
            kinds[type(error).__name__] += 1
            assert not expected, f"resolve rejected {spine.tolist()}: {error}"
    assert kinds["accepted"] == 150 and min(kinds.values()) > 0


def test_forward_kinematics_into_the_other_mode_is_a_typed_error(hybrid: HybridModel) -> None:
    """Strokes of the other-mode pose, guess at that pose: Newton closes there at once."""
    y = _with_spine(OTHER_MODE_SPINE)
    act = hybrid.actuator_positions(np.zeros(20))
    act[:6] = actuator_image(hybrid.exo, "S1_spine", np.array([OTHER_MODE_SPINE]))[0]
    with pytest.raises(AssemblyModeError) as caught:
        hybrid.independent_from_actuators(act, y_guess=y)
    assert caught.value.submechanism == "S1_spine"
    # without a guess, continuation from the design pose stays in the design mode
    y_back = hybrid.independent_from_actuators(act)
    assert reachable_mask(hybrid.exo, "S1_spine", y_back[None, :6])[0]
    assert np.abs(hybrid.actuator_positions(y_back) - act).max() < 1e-9


@pytest.mark.parametrize("noise", [0.002, 0.1])
def test_forward_kinematics_is_right_or_a_typed_error(
    hybrid: HybridModel, samples: np.ndarray, noise: float
) -> None:
    """Guesses off by ``noise`` (m or rad, rms) over the whole reachable set: never a wrong
    answer. From 0.1 off, Newton may reach another solution of the platform's forward
    kinematics (outside Table II or in the other mode: typed errors); the step limit keeps it
    from diverging (undamped, 27 of 200 did)."""
    rng = np.random.default_rng(22)
    lower, upper = hybrid.independent_limits
    failures: list[HybridModelError] = []
    for y in samples[:300]:
        act = hybrid.actuator_positions(y)
        guess = np.clip(y + rng.normal(scale=noise, size=20), lower, upper)
        try:
            y_back = hybrid.independent_from_actuators(act, y_guess=guess)
        except HybridModelError as error:
            failures.append(error)
            continue
        assert np.abs(y_back - y).max() < 1e-9
    diverged = [e for e in failures if isinstance(e, LoopClosureError)]
    assert len(failures) <= (0 if noise < 0.01 else 30)
    assert len(diverged) <= (0 if noise < 0.01 else 8)
