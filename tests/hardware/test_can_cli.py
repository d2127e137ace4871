"""`exo can layout`: text, the JSON contract, refusals (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from server.cli.main import main
from solver.model.limits import actuators


def test_layout_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["can", "layout", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rate_hz"] == 1000.0
    names = [d for bus in summary["buses"] for d in bus["drives"]]
    assert sorted(names) == sorted(spec.name for spec in actuators())
    for bus in summary["buses"]:
        assert bus["protocol"] in ("classic", "fd")
        assert bus["data_bitrate"] == (5_000_000 if bus["protocol"] == "fd" else None)
        assert bus["frames_per_cycle"] == len(bus["payload_bytes"]) == 1 + 2 * len(bus["drives"])
        assert 0.0 < bus["load"] <= 0.7


def test_layout_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["can", "layout"]) == 0
    out = capsys.readouterr().out
    assert "right_hip_knee" in out and "62.0%" in out


def test_over_budget_layout_exits_2_naming_the_bus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = [spec.name for spec in actuators()]
    path = tmp_path / "one_bus.toml"
    path.write_text(
        "[can]\nrate_hz = 1000\n[[can.bus]]\nname = 'everything'\nchannel = 'c0'\n"
        f"protocol = 'classic'\nnominal_bitrate = 1000000\ndrives = {json.dumps(names)}\n",
        encoding="utf-8",
    )
    assert main(["can", "layout", "--config", str(path)]) == 2
    assert "bus 'everything' is loaded" in capsys.readouterr().err


def test_unknown_key_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "typo.toml"
    path.write_text("[can]\nrat_hz = 1000\n", encoding="utf-8")
    assert main(["can", "layout", "--config", str(path)]) == 2
    assert "can.rat_hz: unknown key" in capsys.readouterr().err
