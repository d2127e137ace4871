"""Reachability in actuator space (Table I) and the CLI's exit status on every outcome."""

from __future__ import annotations

import json

import pytest
from solved import exo

import solver.cli.solve as cli_solve
from server.cli.main import main
from solver.errors import Infeasible
from solver.ocp import build_problem, parse_params, solve


def test_com_drop_beyond_the_spine_stroke_is_infeasible_naming_the_actuator() -> None:
    with pytest.raises(Infeasible) as caught:
        build_problem(exo(), parse_params("sit", {"com_drop_m": 0.12}))
    assert caught.value.limit.startswith("spine_actuator_")
    assert caught.value.limit.endswith("(Table I)")
    assert "CoM drop 0.12 m" in caught.value.detail


def test_swing_apex_beyond_the_actuators_is_infeasible() -> None:
    with pytest.raises(Infeasible) as caught:
        build_problem(exo(), parse_params("walk", {"step_height_m": 0.2, "steps": 1}))
    assert "(Table I)" in caught.value.limit or "(Table II)" in caught.value.limit
    assert "mid-swing" in caught.value.detail


def test_cli_reports_an_actuator_limit_as_infeasible(capsys) -> None:
    assert main(["solve", "sit", "--json", "--no-plots", "--com-drop-m", "0.12"]) == 3
    report = json.loads(capsys.readouterr().out)["infeasible"]
    assert "(Table I)" in report["limit"]


def _coarse_sit_failing_validation(problem, backend, **_):
    trajectory = solve(problem, backend)
    failed = {
        "passed": False,
        "checks": {"dynamics_residual": {"value": 9.0, "limit": 0.5, "passed": False}},
        "unavailable": {},
    }
    return trajectory.with_validation(failed)


def test_cli_exit_is_non_zero_when_validation_fails(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(cli_solve, "solve", _coarse_sit_failing_validation)
    out = tmp_path / "sit.traj"
    code = main(
        [
            "solve",
            "sit",
            "--json",
            "--no-plots",
            "--out",
            str(out),
            "--duration-s",
            "0.6",
            "--time-step-s",
            "0.05",
        ]
    )
    assert code == cli_solve.NOT_VALIDATED_EXIT
    result = json.loads(capsys.readouterr().out)
    assert result["validation"]["passed"] is False and out.exists()


def test_cli_reports_a_solver_proven_infeasibility_with_exit_3(capsys, monkeypatch) -> None:
    def infeasible(*_, **__):
        raise Infeasible("friction cone", "IPOPT: Infeasible_Problem_Detected")

    monkeypatch.setattr(cli_solve, "solve", infeasible)
    assert main(["solve", "stand", "--json", "--no-plots", "--backend", "casadi"]) == 3
    report = json.loads(capsys.readouterr().out)["infeasible"]
    assert report == {"limit": "friction cone", "detail": "IPOPT: Infeasible_Problem_Detected"}
