"""The CAN settings: bus layout, rates and supervision times, as one validated object.

The file format is TOML, section ``[can]`` (docs/can-protocol.md, "Configuration"); the
supervisor's configuration file carries this section next to its own, so
:meth:`CanSettings.from_mapping` reads only ``[can]`` and refuses unknown keys inside it.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import can

from hardware.errors import ConfigError
from solver.model.limits import actuators

PROTOCOLS = ("classic", "fd")
# python-can interfaces refused by name: multicast is not loopback (nor a CAN bus).
REFUSED_INTERFACES = {"udp_multicast": "it sends over IP multicast, which is not loopback"}
CLASSIC_MAX_BITRATE = 1_000_000

_CAN_KEYS = {
    "rate_hz",
    "interface",
    "integrity",
    "max_counter_delta",
    "heartbeat_producer_ms",
    "heartbeat_consumer_ms",
    "rpdo_timeout_ms",
    "sync_counter_overflow",
    "bus",
}
_BUS_KEYS = {
    "name",
    "channel",
    "protocol",
    "nominal_bitrate",
    "data_bitrate",
    "drives",
    "interface",
    "options",
}


@dataclass(frozen=True)
class BusSettings:
    """One bus: name, python-can interface and channel, protocol ('classic' or 'fd'), bit
    rates in [bit/s] (``data_bitrate`` for FD only, else None), the actuators on it and extra
    python-can keyword arguments (``options``)."""

    name: str
    channel: str
    protocol: str
    nominal_bitrate: int
    data_bitrate: int | None
    drives: tuple[str, ...]
    interface: str
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CanSettings:
    """The bus layout and the cyclic exchange settings.

    rate_hz: cycle (SYNC) rate in [Hz]; integrity: cyclic PDOs carry counter and CRC (our
    drive profile); max_counter_delta: accepted counter advance 1..this; heartbeat_producer_ms:
    the drives' heartbeat period 0x1017 in [ms]; heartbeat_consumer_ms: the master's timeout
    in [ms]; rpdo_timeout_ms: the drives' connection-loss time for 0x6007 in [ms] (50: twice the
    supervisor's 25 ms loss budget, so the master reacts first and the drives only when it
    cannot);
    sync_counter_overflow: 0x1019 (SYNC counter 1..this, 0 for a SYNC without counter).
    """

    rate_hz: float
    buses: tuple[BusSettings, ...]
    integrity: bool = True
    max_counter_delta: int = 3
    heartbeat_producer_ms: int = 20
    heartbeat_consumer_ms: int = 50
    rpdo_timeout_ms: int = 50
    sync_counter_overflow: int = 240

    @property
    def period_s(self) -> float:
        """Cycle period in [s]."""
        return 1.0 / self.rate_hz

    @property
    def drive_names(self) -> tuple[str, ...]:
        """Every actuator of the layout, in Table I order."""
        on_bus = {d for bus in self.buses for d in bus.drives}
        return tuple(spec.name for spec in actuators() if spec.name in on_bus)

    def with_rate(self, rate_hz: float) -> CanSettings:
        """The same layout at another rate."""
        return replace(self, rate_hz=float(rate_hz))

    def with_channel_prefix(self, prefix: str) -> CanSettings:
        """The same layout on channels named ``prefix + channel`` (separate virtual buses)."""
        return replace(
            self, buses=tuple(replace(b, channel=prefix + b.channel) for b in self.buses)
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> CanSettings:
        """Read the ``[can]`` section of a TOML file."""
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as error:
            raise ConfigError(str(path), f"cannot read: {error}") from error
        return cls.from_mapping(data)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> CanSettings:
        """Validate a parsed configuration (its ``can`` table); unknown keys are refused."""
        section = data.get("can")
        if not isinstance(section, Mapping):
            raise ConfigError("can", "the [can] section is missing")
        _refuse_unknown("can", section, _CAN_KEYS)
        interface = _string("can.interface", section.get("interface", "virtual"))
        buses = section.get("bus")
        if not isinstance(buses, list) or not buses:
            raise ConfigError("can.bus", "at least one [[can.bus]] table is required")
        parsed = tuple(_bus(f"can.bus[{i}]", b, interface) for i, b in enumerate(buses))
        settings = cls(
            rate_hz=_number("can.rate_hz", section.get("rate_hz", 1000.0), 1.0, 20_000.0),
            buses=parsed,
            integrity=_boolean("can.integrity", section.get("integrity", True)),
            max_counter_delta=_integer("can.max_counter_delta", section, 3, 1, 15),
            heartbeat_producer_ms=_integer("can.heartbeat_producer_ms", section, 20, 1, 65535),
            heartbeat_consumer_ms=_integer("can.heartbeat_consumer_ms", section, 50, 1, 65535),
            rpdo_timeout_ms=_integer("can.rpdo_timeout_ms", section, 50, 1, 65535),
            sync_counter_overflow=_integer("can.sync_counter_overflow", section, 240, 0, 240),
        )
        _check_layout(settings)
        return settings

    @classmethod
    def default(cls) -> CanSettings:
        """The default layout: six CAN FD buses (1 / 5 Mbit/s), the paper's 1 kHz.

        Spine actuators 1-3 and 4-6, and per leg the hip motors with the knee, and the ankle
        motors: 3 or 4 drives a bus, at most 62 % load at 1 kHz (docs/can-protocol.md).
        """
        names = [spec.name for spec in actuators()]
        groups = {
            "spine_a": names[0:3],
            "spine_b": names[3:6],
            "right_hip_knee": names[6:10],
            "right_ankle": names[10:13],
            "left_hip_knee": names[13:17],
            "left_ankle": names[17:20],
        }
        buses = tuple(
            BusSettings(name, f"exo-{name}", "fd", 1_000_000, 5_000_000, tuple(drives), "virtual")
            for name, drives in groups.items()
        )
        return cls(rate_hz=1000.0, buses=buses)


def _refuse_unknown(key: str, table: Mapping[str, Any], known: set[str]) -> None:
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(
            f"{key}.{unknown[0]}", f"unknown key (known keys: {', '.join(sorted(known))})"
        )


def _string(key: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(key, f"must be a non-empty string, got {value!r}")
    return value


def _boolean(key: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(key, f"must be true or false, got {value!r}")
    return value


def _number(key: str, value: object, lower: float, upper: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(key, f"must be a number, got {value!r}")
    if not lower <= value <= upper:
        raise ConfigError(key, f"must lie in [{lower:g}, {upper:g}], got {value!r}")
    return float(value)


def _integer(key: str, table: Mapping[str, Any], default: int, lower: int, upper: int) -> int:
    value = table.get(key.rsplit(".", 1)[1], default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(key, f"must be an integer, got {value!r}")
    if not lower <= value <= upper:
        raise ConfigError(key, f"must lie in [{lower}, {upper}], got {value!r}")
    return value


def _interface(key: str, value: object) -> str:
    name = _string(key, value)
    if name in REFUSED_INTERFACES:
        raise ConfigError(key, f"interface {name!r} is refused: {REFUSED_INTERFACES[name]}")
    if name not in can.interfaces.VALID_INTERFACES:
        raise ConfigError(key, f"unknown python-can interface {name!r}")
    return name


def _bus(key: str, table: object, interface: str) -> BusSettings:
    if not isinstance(table, Mapping):
        raise ConfigError(key, "must be a table")
    _refuse_unknown(key, table, _BUS_KEYS)
    for required in ("name", "channel", "protocol", "nominal_bitrate", "drives"):
        if required not in table:
            raise ConfigError(f"{key}.{required}", "is required")
    protocol = table["protocol"]
    if protocol not in PROTOCOLS:
        raise ConfigError(f"{key}.protocol", f"must be 'classic' or 'fd', got {protocol!r}")
    nominal = table["nominal_bitrate"]
    if isinstance(nominal, bool) or not isinstance(nominal, int) or nominal <= 0:
        raise ConfigError(f"{key}.nominal_bitrate", f"must be a positive integer, got {nominal!r}")
    if nominal > CLASSIC_MAX_BITRATE:
        raise ConfigError(f"{key}.nominal_bitrate", "CAN arbitration runs at 1 Mbit/s at most")
    data = table.get("data_bitrate")
    if protocol == "classic" and data is not None:
        raise ConfigError(f"{key}.data_bitrate", "only a CAN FD bus has a data bit rate")
    if protocol == "fd" and (isinstance(data, bool) or not isinstance(data, int) or data < nominal):
        raise ConfigError(
            f"{key}.data_bitrate", f"a CAN FD bus needs an integer >= nominal, got {data!r}"
        )
    drives = table["drives"]
    if not isinstance(drives, list) or not all(isinstance(d, str) for d in drives):
        raise ConfigError(f"{key}.drives", "must be a list of actuator names")
    options = table.get("options", {})
    if not isinstance(options, Mapping):
        raise ConfigError(f"{key}.options", "must be a table of python-can arguments")
    return BusSettings(
        name=_string(f"{key}.name", table["name"]),
        channel=_string(f"{key}.channel", table["channel"]),
        protocol=protocol,
        nominal_bitrate=nominal,
        data_bitrate=data,
        drives=tuple(drives),
        interface=_interface(f"{key}.interface", table.get("interface", interface)),
        options=dict(options),
    )


def _check_layout(settings: CanSettings) -> None:
    known = [spec.name for spec in actuators()]
    seen: dict[str, str] = {}
    names = [b.name for b in settings.buses]
    if len(set(names)) != len(names):
        raise ConfigError("can.bus", f"bus names must be unique, got {names}")
    for i, bus in enumerate(settings.buses):
        for drive in bus.drives:
            if drive not in known:
                raise ConfigError(f"can.bus[{i}].drives", f"unknown actuator {drive!r}")
            if drive in seen:
                raise ConfigError(
                    f"can.bus[{i}].drives", f"{drive!r} is already on bus {seen[drive]!r}"
                )
            seen[drive] = bus.name
    missing = [name for name in known if name not in seen]
    if missing:
        raise ConfigError("can.bus", f"actuators on no bus: {', '.join(missing)}")
    if settings.heartbeat_consumer_ms <= settings.heartbeat_producer_ms:
        raise ConfigError(
            "can.heartbeat_consumer_ms", "must be longer than can.heartbeat_producer_ms"
        )
