"""The optional wearer adds de Leva's segments to the links they are strapped to."""

import numpy as np
import pytest

from solver.model import SOLE_FRAMES, InvalidWearer, Wearer, build_model, posture
from solver.model.support import margin_in_polygon_m, support_polygon_m


@pytest.fixture(scope="module")
def robot():
    return build_model()


@pytest.mark.parametrize(("height_m", "mass_kg"), [(1.60, 55.0), (1.75, 75.0), (1.92, 98.0)])
def test_wearer_adds_exactly_its_body_mass(robot, height_m, mass_kg):
    loaded = build_model(Wearer(height_m, mass_kg))
    assert loaded.total_mass_kg() == pytest.approx(robot.total_mass_kg() + mass_kg, abs=1e-9)


def test_wearer_raises_the_com_plausibly(robot):
    wearer = Wearer(1.75, 75.0)
    loaded = build_model(wearer)
    q = posture(robot, "standing")
    q_loaded = posture(loaded, "standing")
    robot_com, loaded_com = robot.com_m(q), loaded.com_m(q_loaded)
    # The wearer's own CoM, recovered from the two models.
    wearer_com = (
        loaded_com * loaded.total_mass_kg() - robot_com * robot.total_mass_kg()
    ) / wearer.body_mass_kg
    # Adult whole-body CoM is at 0.55-0.57 of stature (Winter 2009); the exoskeleton's fixed
    # leg length shifts it a little, so allow 0.50-0.62.
    assert 0.50 < wearer_com[2] / wearer.height_m < 0.62
    assert loaded_com[2] > robot_com[2] + 0.05
    assert margin_in_polygon_m(loaded_com, support_polygon_m(loaded, q_loaded, SOLE_FRAMES)) > 0.03


def test_heavier_wearer_moves_the_com_further_towards_its_own():
    q_light = build_model(Wearer(1.75, 60.0))
    q_heavy = build_model(Wearer(1.75, 100.0))
    light = q_light.com_m(posture(q_light, "standing"))
    heavy = q_heavy.com_m(posture(q_heavy, "standing"))
    assert heavy[2] > light[2]


@pytest.mark.parametrize(
    ("height_m", "mass_kg", "message"),
    [
        (-1.0, 70.0, r"wearer height = -1 m is outside \[1.45, 2\] m"),
        (1.75, 0.0, r"wearer body mass = 0 kg is outside \[40, 120\] kg"),
        (2.5, 70.0, r"wearer height = 2.5 m"),
    ],
)
def test_out_of_range_wearer_is_refused_with_the_field_and_bounds(height_m, mass_kg, message):
    with pytest.raises(InvalidWearer, match=message):
        Wearer(height_m, mass_kg)


def test_wearer_segments_are_valid_rigid_bodies():
    loaded = build_model(Wearer(1.75, 75.0))
    for inertia in loaded.model.inertias[1:]:
        assert np.linalg.eigvalsh(inertia.inertia).min() > 0
