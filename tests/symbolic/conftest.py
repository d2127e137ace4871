"""Models, random states and the tolerance shared by the symbolic-dynamics tests.

Tolerance: ``|ours - pinocchio|_inf <= 1e-9 * max(1, |pinocchio|_inf)``, i.e. absolute 1e-9
for quantities up to order one and relative 1e-9 beyond (torques of a 70 kg model, the
accelerations of light bodies).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

TOLERANCE = 1e-9
N_STATES = 50


def assert_close(actual: object, expected: object, tol: float = TOLERANCE) -> float:
    """Assert the mixed absolute/relative bound above; return the error for reports."""
    expected = np.asarray(expected, dtype=float)
    actual = np.asarray(actual, dtype=float).reshape(expected.shape)
    error = float(np.max(np.abs(actual - expected), initial=0.0))
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    assert error <= tol * scale, f"error {error:.3e} > {tol:.0e} * {scale:.3e}"
    return error


@dataclass(frozen=True)
class State:
    """A random state: q on the manifold, v, a, tau and per-joint external forces."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    fext: list[pin.Force]


def random_states(model: pin.Model, n: int = N_STATES, seed: int = 0) -> Iterator[State]:
    """``n`` reproducible random states (``pin.randomConfiguration`` within finite bounds)."""
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield State(
            q=pin.randomConfiguration(model),
            v=rng.normal(size=model.nv),
            a=rng.normal(size=model.nv),
            tau=rng.normal(size=model.nv),
            fext=[pin.Force(rng.normal(size=6)) for _ in range(model.njoints)],
        )


def _bounded(model: pin.Model) -> pin.Model:
    """Finite position bounds (free-flyer translation in [-1, 1] m) for randomConfiguration."""
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    lower[~np.isfinite(lower) | (lower < -3.0)] = -3.0
    upper[~np.isfinite(upper) | (upper > 3.0)] = 3.0
    for joint in model.joints[1:]:
        if joint.shortname() == "JointModelFreeFlyer":
            lower[joint.idx_q : joint.idx_q + 3] = -1.0
            upper[joint.idx_q : joint.idx_q + 3] = 1.0
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    return model


def build_hand_model(free_flyer: bool) -> pin.Model:
    """A small tree with unaligned revolute/prismatic joints, aligned prismatic ones,
    two branches and operational frames at random placements."""
    rng = np.random.default_rng(7)
    pin.seed(7)

    def axis() -> np.ndarray:
        u = rng.normal(size=3)
        return u / np.linalg.norm(u)

    model = pin.Model()
    root = 0
    if free_flyer:
        root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Random(), "base")
        model.appendBodyToJoint(root, pin.Inertia.Random(), pin.SE3.Identity())
    tree = [
        ("hip", root, pin.JointModelRevoluteUnaligned(axis())),
        ("slide", "hip", pin.JointModelPX()),
        ("telescope", "slide", pin.JointModelPrismaticUnaligned(axis())),
        ("wrist", "telescope", pin.JointModelRY()),
        ("turn", "hip", pin.JointModelRZ()),
        ("lift", "turn", pin.JointModelPY()),
        ("twist", "lift", pin.JointModelRevoluteUnaligned(axis())),
        ("roll", "twist", pin.JointModelRX()),
        ("drop", "roll", pin.JointModelPZ()),
    ]
    ids = {}
    for name, parent, joint_model in tree:
        parent_id = parent if isinstance(parent, int) else ids[parent]
        ids[name] = model.addJoint(parent_id, joint_model, pin.SE3.Random(), name)
        model.appendBodyToJoint(ids[name], pin.Inertia.Random(), pin.SE3.Identity())
    for name in ("wrist", "drop", "hip"):
        model.addFrame(
            pin.Frame(f"{name}_tip", ids[name], 0, pin.SE3.Random(), pin.FrameType.OP_FRAME)
        )
    return _bounded(model)


def _exoskeleton() -> pin.Model | None:
    if importlib.util.find_spec("solver.model") is None:
        return None
    from solver.model import build_model

    return _bounded(build_model().model.copy())


def _with_armature(model: pin.Model) -> pin.Model:
    """``model`` with a random armature [kg or kg m^2] on every DoF past the base: our
    dynamics must add it as Pinocchio's CRBA, RNEA and ABA do."""
    armature = np.zeros(model.nv)
    armature[6:] = np.random.default_rng(3).uniform(0.01, 0.5, model.nv - 6)
    model.armature = armature
    return model


def _models() -> dict[str, pin.Model]:
    models = {
        "humanoid": _with_armature(_bounded(pin.buildSampleModelHumanoid())),
        "hand_fixed": build_hand_model(free_flyer=False),
        "hand_free_flyer": build_hand_model(free_flyer=True),
    }
    exo = _exoskeleton()
    if exo is not None:
        models["exoskeleton"] = exo
    return models


MODELS = _models()


@pytest.fixture(params=sorted(MODELS), scope="module")
def model_name(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture(scope="module")
def model(model_name: str) -> pin.Model:
    return MODELS[model_name]


def sample_frames(model: pin.Model) -> list[int]:
    """A few frames worth testing: the last frame of several branches."""
    ids = [len(model.frames) - 1, len(model.frames) // 2, len(model.frames) // 3]
    return sorted(set(ids))
