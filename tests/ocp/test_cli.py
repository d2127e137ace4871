"""`exo solve`: JSON contract, written files, infeasible report."""

from __future__ import annotations

import json

import pytest

from server.cli.main import main


@pytest.mark.slow
def test_exo_solve_sit_json(tmp_path, capsys) -> None:
    out = tmp_path / "sit.traj"
    assert main(["solve", "sit", "--json", "--out", str(out), "--com-drop-m", "0.05"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"converged", "iterations", "solve_time_s", "cost", "out", "validation"} <= set(result)
    assert result["out"] == str(out) and out.exists()
    assert result["validation"]["passed"]
    drop = result["validation"]["checks"]["com_drop_error_m"]
    assert set(drop) == {"value", "limit", "passed"} and drop["value"] < 0.01
    assert (tmp_path / "sit_knee_joints.png").exists()
    assert (tmp_path / "sit_hip_joints.png").exists()


def test_exo_solve_infeasible_names_the_limit(capsys) -> None:
    assert main(["solve", "walk", "--json", "--step-length-m", "0.8"]) == 3
    report = json.loads(capsys.readouterr().out)["infeasible"]
    assert "(Table II)" in report["limit"] and "step length 0.8 m" in report["detail"]


def test_exo_solve_bad_parameter_is_a_command_error(capsys) -> None:
    assert main(["solve", "sit", "--time-step-s", "1.0"]) == 2
    assert "time_step_s" in capsys.readouterr().err
