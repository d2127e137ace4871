"""The [can] settings: the documented TOML, validation and refusals with exact messages."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from hardware.canbus.settings import CanSettings
from hardware.errors import ConfigError

DOC = Path(__file__).parents[2] / "docs" / "can-protocol.md"


def _documented_toml() -> str:
    text = DOC.read_text(encoding="utf-8")
    return re.search(r"```toml\n(.*?)```", text, re.S).group(1)


def test_the_documented_example_is_the_default_layout() -> None:
    settings = CanSettings.from_mapping(tomllib.loads(_documented_toml()))
    assert settings == CanSettings.default()


def _minimal(**bus) -> dict:
    default = CanSettings.default()
    buses = [
        {
            "name": b.name,
            "channel": b.channel,
            "protocol": b.protocol,
            "nominal_bitrate": b.nominal_bitrate,
            "data_bitrate": b.data_bitrate,
            "drives": list(b.drives),
        }
        for b in default.buses
    ]
    buses[0].update(bus)
    return {"can": {"rate_hz": 500, "bus": buses}, "supervisor": {"anything": 1}}


def test_other_sections_are_left_to_their_owners() -> None:
    assert CanSettings.from_mapping(_minimal()).rate_hz == 500.0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"speed": 3}, r"can.bus\[0\].speed: unknown key"),
        ({"interface": "udp_multicast"}, r"interface 'udp_multicast' is refused"),
        ({"interface": "no_such_thing"}, r"unknown python-can interface"),
        ({"protocol": "flexray"}, r"must be 'classic' or 'fd'"),
        ({"protocol": "classic"}, r"only a CAN FD bus has a data bit rate"),
        ({"data_bitrate": 500_000}, r"needs an integer >= nominal"),
        ({"nominal_bitrate": 2_000_000}, r"1 Mbit/s at most"),
        ({"drives": ["spine_actuator_1", "spine_actuator_1"]}, r"already on bus"),
        ({"drives": ["spine_actuator_9"]}, r"unknown actuator 'spine_actuator_9'"),
        ({"drives": ["spine_actuator_1"]}, r"actuators on no bus: spine_actuator_2"),
    ],
)
def test_invalid_buses_are_refused(change: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        CanSettings.from_mapping(_minimal(**change))


def test_unknown_can_keys_are_refused() -> None:
    data = _minimal()
    data["can"]["rate"] = 1000
    with pytest.raises(ConfigError, match=r"can.rate: unknown key \(known keys: bus, "):
        CanSettings.from_mapping(data)


def test_missing_section_and_bad_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="the \\[can\\] section is missing"):
        CanSettings.from_mapping({"supervisor": {}})
    path = tmp_path / "bad.toml"
    path.write_text("[can\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="cannot read"):
        CanSettings.from_toml(path)


def test_a_loop_deadline_beyond_the_drives_connection_loss_time_is_refused() -> None:
    from hardware.supervisor.settings import RobotConfiguration, SupervisorSettings

    can = CanSettings.default()
    assert can.rpdo_timeout_ms == 50
    RobotConfiguration(can, SupervisorSettings(deadline_budget_s=0.049))
    with pytest.raises(ConfigError, match=r"0.05 s must be shorter than .* = 50 ms"):
        RobotConfiguration(can, SupervisorSettings(deadline_budget_s=0.05))
