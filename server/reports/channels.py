"""Units and groups of the recorded channels ``{actuator}.{quantity}`` (Table I actuators)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from solver.model.limits import ActuatorSpec, actuators

GROUPS = ("knee", "hip", "ankle", "spine")  # the report's order: the paper's primary joints first
_UNITS = {
    ("linear", "position"): "m",
    ("linear", "velocity"): "m/s",
    ("linear", "force"): "N",
    ("rotary", "position"): "rad",
    ("rotary", "velocity"): "rad/s",
    ("rotary", "force"): "Nm",
}


class UnknownChannel(ValueError):
    """A log names a channel that is not ``{Table I actuator}.{position|velocity|force}``."""

    def __init__(self, channel: str) -> None:
        super().__init__(
            f"channel {channel!r} is not '<actuator>.<position|velocity|force>' of a Table I "
            "actuator"
        )
        self.channel = channel


@cache
def _specs() -> dict[str, ActuatorSpec]:
    return {spec.name: spec for spec in actuators()}


@dataclass(frozen=True)
class Channel:
    """One recorded channel: its actuator, quantity, SI unit and joint group."""

    name: str
    actuator: str
    quantity: str
    unit: str
    group: str


def group_of(actuator: str) -> str:
    """``knee``, ``hip``, ``ankle`` or ``spine`` of a Table I actuator name."""
    for group in GROUPS:
        if group in actuator:
            return group
    raise UnknownChannel(actuator)


def parse_channel(name: str) -> Channel:
    """The channel ``name``; UnknownChannel when it is not one the supervisor records."""
    actuator, _, quantity = name.rpartition(".")
    spec = _specs().get(actuator)
    if spec is None or (spec.kind, quantity) not in _UNITS:
        raise UnknownChannel(name)
    return Channel(name, actuator, quantity, _UNITS[(spec.kind, quantity)], group_of(actuator))


def unit_suffix(unit: str) -> str:
    """A unit as a name suffix: ``m/s`` -> ``m_per_s`` (for CSV headers)."""
    return unit.replace("/", "_per_")
