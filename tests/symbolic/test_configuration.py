"""integrate / difference / neutral against Pinocchio, including the small-angle branches."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solver.symbolic import difference_function, integrate_function, neutral_configuration
from solver.symbolic.configuration import placement_log, rotation_log

from .conftest import assert_close, random_states


@pytest.fixture(scope="module")
def functions(model: pin.Model) -> tuple:
    return integrate_function(model), difference_function(model)


def test_neutral(model: pin.Model) -> None:
    assert_close(neutral_configuration(model), pin.neutral(model))


def test_integrate_and_difference_match_pinocchio(model: pin.Model, functions: tuple) -> None:
    integrate, difference = functions
    states = list(random_states(model))
    for state, other in zip(states, states[1:] + states[:1], strict=True):
        for scale in (1.0, 3.0, 1e-6, 0.0):
            v = scale * state.v
            assert_close(integrate(state.q, v), pin.integrate(model, state.q, v))
        assert_close(difference(state.q, other.q), pin.difference(model, state.q, other.q))
        assert_close(difference(state.q, state.q), np.zeros(model.nv))
        q_near = pin.integrate(model, state.q, 1e-7 * state.v)
        assert_close(difference(state.q, q_near), pin.difference(model, state.q, q_near))


def test_difference_inverts_integrate(model: pin.Model, functions: tuple) -> None:
    integrate, difference = functions
    for state in random_states(model, n=10):
        q_next = np.asarray(integrate(state.q, 0.5 * state.v)).ravel()
        assert_close(difference(state.q, q_next), 0.5 * state.v)


def test_logs_match_pinocchio() -> None:
    pin.seed(3)
    for angle in (0.0, 1e-9, 1e-5, 0.3, 2.0, 3.0):
        axis = np.random.default_rng(int(angle * 10)).normal(size=3)
        w = angle * axis / np.linalg.norm(axis)
        placement = pin.SE3(pin.exp3(w), np.array([0.3, -0.2, 0.5]))
        assert_close(rotation_log(placement.rotation), pin.log3(placement.rotation))
        assert_close(
            placement_log(placement.rotation, placement.translation),
            pin.log6(placement).vector,
        )
