"""`exo hybrid info|check|resolve` and `exo model export` contracts."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from server.cli.main import main
from solver.hybrid import HybridModel


def test_info_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hybrid", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (
        info["spanning_tree_joints"],
        info["constraints"],
        info["independent"],
        info["actuated"],
    ) == (122, 102, 20, 20)
    assert [s["constraints"] for s in info["submechanisms"]] == [18, 18, 6, 18, 18, 6, 18]


def test_resolve_json_and_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hybrid", "resolve", "--y", json.dumps([0.0] * 20), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["q"]) == len(out["joints"]) == 122
    assert main(["hybrid", "resolve", "--y", json.dumps([0.0] * 9 + [0.2] + [0.0] * 10)]) == 2
    assert "right_knee = 0.2 is outside its Table II range" in capsys.readouterr().err
    # review: non-numeric input printed a traceback and exited 1
    assert main(["hybrid", "resolve", "--y", json.dumps(["a"] * 20)]) == 2
    assert "y: expected 20 real numbers, got text" in capsys.readouterr().err
    assert main(["hybrid", "resolve", "--y", "5"]) == 2
    assert "y: expected 20 values, got shape ()" in capsys.readouterr().err


def test_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hybrid", "check", "--samples", "5", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["worst"]["phi_m"] < 1e-9
    assert 0.0 < report["reachable_share"]["total"] < 1.0


def test_model_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", "export", "--out", str(tmp_path)]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {
        "tree.urdf",
        "spanning_tree.urdf",
        "closures.yaml",
    }


def test_fresh_build_directory_compiles_the_library(tmp_path: Path) -> None:
    """A fresh clone has no build/: the C library is generated and compiled on first use."""
    from solver.hybrid import build_hybrid_model

    hybrid = build_hybrid_model(build_dir=tmp_path)
    assert hybrid.library.parent == tmp_path and hybrid.library.exists()
    # the library and its sha256 sidecar, no scratch files left
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        hybrid.library.name,
        hybrid.library.name + ".sha256",
    ]
    assert hybrid.counts()["constraints"] == 102


def test_check_round_trip_starts_from_a_perturbed_guess(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review finding 5: from y_guess = y the round trip had nothing to do and could not fail."""
    from solver.cli.hybrid import hybrid_check

    calls: list[float] = []
    original = HybridModel.independent_from_actuators

    def spy(self: HybridModel, act: object, y_guess: object = None) -> np.ndarray:
        y_back = original(self, act, y_guess=y_guess)
        calls.append(float(np.abs(np.asarray(y_guess) - y_back).max()))
        return y_back

    monkeypatch.setattr(HybridModel, "independent_from_actuators", spy)
    report = hybrid_check(hybrid, 5, seed=1)
    assert len(calls) == 5 and min(calls) > 1e-4
    assert report["worst"]["round_trip"] < 1e-9
