"""`exo model` from the shell: the JSON contract, the URDF file and clear errors."""

import json
import subprocess
import sys

import pinocchio as pin
import pytest


def exo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "server.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_info_json_is_a_stable_contract():
    result = exo("model", "info", "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["total_mass_kg"] == pytest.approx(34.68)
    assert (info["nq"], info["nv"]) == (27, 26)
    assert len(info["com_standing_m"]) == 3
    assert [j["name"] for j in info["joints"]][:3] == ["spine_x", "spine_y", "spine_z"]
    assert set(info["joints"][0]) >= {"name", "type", "lower", "upper"}
    assert len(info["actuators"]) == 20
    assert set(info["actuators"][0]) >= {"name", "kind", "limit", "max_velocity", "lower", "upper"}
    knee = next(j for j in info["joints"] if j["name"] == "left_knee")
    assert (knee["type"], knee["lower"], knee["upper"]) == ("prismatic", -0.064, 0.09)


def test_info_with_wearer_adds_the_wearer_mass():
    result = exo("model", "info", "--json", "--wearer-height", "1.8", "--wearer-mass", "80")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["total_mass_kg"] == pytest.approx(114.68)


def test_text_info_lists_joints_and_actuators():
    result = exo("model", "info")
    assert result.returncode == 0
    assert "34.680 kg" in result.stdout and "right_knee_actuator" in result.stdout


def test_urdf_command_writes_a_file_pinocchio_loads(tmp_path):
    out = tmp_path / "nested" / "exo.urdf"
    result = exo("model", "urdf", "--out", str(out))
    assert result.returncode == 0, result.stderr
    model = pin.buildModelFromXML(out.read_text(), pin.JointModelFreeFlyer())
    assert model.nv == 26


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("model", "info", "--wearer-height", "-1", "--wearer-mass", "70"),
            "wearer height = -1 m is outside [1.45, 2] m",
        ),
        (
            ("model", "info", "--wearer-height", "1.7"),
            "--wearer-height and --wearer-mass must be given together",
        ),
        (("model", "posture", "lying"), "unknown posture 'lying'"),
    ],
)
def test_bad_arguments_give_a_clear_error_and_exit_code_2(args, message):
    result = exo(*args)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_posture_json_reports_the_balance_margin():
    result = exo("model", "posture", "sitting", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["com_support_margin_m"] > 0.03
    assert report["joints"]["right_knee"] == pytest.approx(0.08)
