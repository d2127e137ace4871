"""The model carries the paper's numbers: Table I actuators, Table II ranges, 34.68 kg."""

import pytest

from solver.model import TOTAL_MASS_KG, Masses, actuators, build_model

# Paper Table II, copied here independently of solver.model.limits.
TABLE_II = {
    "spine_x": (-0.143, 0.122),
    "spine_y": (-0.153, 0.153),
    "spine_z": (-0.056, 0.057),
    "spine_roll": (-0.576, 0.585),
    "spine_pitch": (-0.576, 0.576),
    "spine_yaw": (-1.518, 1.518),
    "knee": (-0.064, 0.09),
    "hip_roll": (-0.349, 0.646),
    "hip_pitch": (-0.262, 0.611),
    "hip_yaw": (-0.349, 0.646),
    "ankle_roll": (-0.349, 0.646),
    "ankle_pitch": (-0.262, 0.611),
    "ankle_yaw": (-0.349, 0.646),
}
# Paper Table I: (count, kind, force N / torque Nm, max velocity, range).
TABLE_I = {
    "spine_actuator": (6, "linear", 570.0, 0.34, (0.0, 0.11)),
    "knee_actuator": (2, "linear", 662.0, 0.34, (-0.064, 0.09)),
    "hip_motor": (6, "rotary", 176.0, 2.39, (-0.436, 0.436)),
    "ankle_motor": (6, "rotary", 28.0, 7.17, (-0.436, 0.436)),
}
PAPER_ORDER = [
    "spine_x",
    "spine_y",
    "spine_z",
    "spine_roll",
    "spine_pitch",
    "spine_yaw",
    *[
        f"{side}_{kind}"
        for side in ("right", "left")
        for kind in (
            "hip_roll",
            "hip_pitch",
            "hip_yaw",
            "knee",
            "ankle_roll",
            "ankle_pitch",
            "ankle_yaw",
        )
    ],
]


@pytest.fixture(scope="module")
def exo():
    return build_model()


def test_total_mass_is_the_papers(exo):
    assert exo.total_mass_kg() == pytest.approx(34.68, abs=1e-9)
    assert Masses().total_kg() == pytest.approx(TOTAL_MASS_KG, abs=1e-12)


def test_joints_are_floating_base_plus_twenty_in_paper_order(exo):
    assert exo.model.nq == 7 + 20 and exo.model.nv == 6 + 20
    assert exo.model.names[1] == "root_joint"
    assert list(exo.joint_names) == PAPER_ORDER


@pytest.mark.parametrize("name", PAPER_ORDER)
def test_every_joint_range_equals_table_ii(exo, name):
    kind = name.removeprefix("right_").removeprefix("left_")
    index = exo.joint_q_index(name)
    assert (exo.model.lowerPositionLimit[index], exo.model.upperPositionLimit[index]) == TABLE_II[
        kind
    ]


def test_knee_is_prismatic_and_the_rest_of_the_legs_revolute(exo):
    for name in PAPER_ORDER:
        shortname = exo.model.joints[exo.model.getJointId(name)].shortname()
        prismatic = name.endswith("knee") or name in ("spine_x", "spine_y", "spine_z")
        assert ("JointModelP" in shortname) == prismatic, (name, shortname)


def test_actuator_table_equals_table_i():
    specs = actuators()
    assert len(specs) == 20
    for group, (count, kind, limit, velocity, (lower, upper)) in TABLE_I.items():
        members = [a for a in specs if group in a.name]
        assert len(members) == count, group
        for actuator in members:
            assert (
                actuator.kind,
                actuator.limit,
                actuator.max_velocity,
                actuator.lower,
                actuator.upper,
            ) == (kind, limit, velocity, lower, upper)


def test_actuators_follow_the_submechanism_order():
    order = [a.submechanism for a in actuators()]
    assert order == (
        ["S1_spine"] * 6
        + ["S2_right_hip"] * 3
        + ["S3_right_knee"]
        + ["S4_right_ankle"] * 3
        + ["S5_left_hip"] * 3
        + ["S6_left_knee"]
        + ["S7_left_ankle"] * 3
    )


def test_effort_limits_are_attached_to_the_model(exo):
    knee = exo.joint_v_index("right_knee")
    hip = exo.joint_v_index("left_hip_pitch")
    assert exo.model.effortLimit[knee] == 662.0
    assert exo.model.effortLimit[hip] == 176.0
    assert exo.model.velocityLimit[exo.joint_v_index("right_ankle_roll")] == 7.17
