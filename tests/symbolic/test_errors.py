"""Inputs are validated where they enter, with exact messages."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solver.symbolic import (
    FrameContact,
    InvalidContactError,
    SymbolicModelError,
    UnknownActuationError,
    UnknownFrameError,
    UnknownReferenceFrameError,
    UnsupportedJointError,
    contact_dynamics_function,
    frame_velocity_function,
    read_tree,
    rnea_function,
)

from .conftest import MODELS


def test_unsupported_joint_is_named() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "hinge")
    model.addJoint(1, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(UnsupportedJointError) as error:
        rnea_function(model)
    assert error.value.joint_id == 2
    assert str(error.value).startswith(
        "joint 2 'ball' has unsupported type JointModelSpherical; supported types: "
        "JointModelFreeFlyer, JointModelRX"
    )
    assert isinstance(error.value, SymbolicModelError)


def test_unknown_frame() -> None:
    with pytest.raises(UnknownFrameError, match=r"^frame 'nose' is not in the model; available"):
        frame_velocity_function(MODELS["hand_fixed"], "nose", pin.LOCAL)


def test_unknown_reference_frame() -> None:
    with pytest.raises(UnknownReferenceFrameError, match=r"is not one of pin\.LOCAL"):
        frame_velocity_function(MODELS["hand_fixed"], "wrist_tip", "GLOBAL")


@pytest.mark.parametrize(
    ("contact", "message"),
    [
        (
            FrameContact("wrist_tip", 4),
            "contact on frame 'wrist_tip': dimension must be 3 or 6, got 4",
        ),
        (
            FrameContact("wrist_tip", 3, (1.0, 0.0)),
            "contact on frame 'wrist_tip': a position gain kp != 0 needs a reference",
        ),
        (
            FrameContact("wrist_tip", 6, (1.0, 0.0), np.zeros(3)),
            "contact on frame 'wrist_tip': a 6D contact reference must be a pin.SE3",
        ),
        (
            FrameContact("wrist_tip", 3, (1.0, 0.0), pin.SE3.Identity()),
            "contact on frame 'wrist_tip': a 3D contact reference must be a 3-vector",
        ),
    ],
)
def test_invalid_contact(contact: FrameContact, message: str) -> None:
    with pytest.raises(InvalidContactError) as error:
        contact_dynamics_function(MODELS["hand_fixed"], [contact])
    assert str(error.value) == message


def test_actuation_must_exist_and_fit() -> None:
    with pytest.raises(UnknownActuationError) as error:
        contact_dynamics_function(MODELS["hand_fixed"], [], "floating_base")
    assert str(error.value) == (
        "actuation 'floating_base': the first joint of the model is no free flyer"
    )
    with pytest.raises(UnknownActuationError, match=r"^actuation 'legs': must be 'full' or"):
        contact_dynamics_function(MODELS["hand_fixed"], [], "legs")


def test_tree_dof_parents() -> None:
    tree = read_tree(MODELS["hand_free_flyer"])
    assert tree.dof_parent[:7] == (-1, 0, 1, 2, 3, 4, 5)
    assert all(parent < dof for dof, parent in enumerate(tree.dof_parent))
