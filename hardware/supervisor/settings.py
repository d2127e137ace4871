"""The supervisor's settings: the ``[supervisor]`` section of the one configuration file.

The same TOML file carries the ``[can]`` section (``hardware.canbus.settings``); each
section is validated by its owner and unknown keys are refused. Times in [s], lengths in
[m], angles in [rad]. docs/supervisor.md explains every default.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from hardware.canbus.settings import CanSettings
from hardware.errors import ConfigError

SIMULATED_RATE_HZ = 250.0


@dataclass(frozen=True)
class SupervisorSettings:
    """Runtime safety thresholds and recording of the supervisor.

    tracking_tolerance_m / _rad: |measured - reference| per actuator that aborts and holds;
    loss_budget_s: the longest a drive's status may be missing (lost, late or rejected
    frames, extrapolated meanwhile) before a communication-loss stop (25 ms: Franka stops
    after 20 lost 1 ms packets); console_timeout_s: the longest the console's liveness token
    may go unrenewed while a motion runs; watchdog_window_s: the longest between two loop
    checkpoints; deadline_budget_s: the longest a cycle may start late before a loop-deadline
    stop (40 ms: below the drives' 50 ms 0x6007 timeout, above the stalls of a shared
    machine, during which the drives hold their last set-point); stop_cycles: cycles the
    stop set-point is repeated after standstill; batch_s:
    recording batch length; simulate: run the simulated robot on the buses in this process;
    start_pose: the simulated robot's posture at power-on (a named posture); sim_load_scale:
    the simulated load over the planned one (the digital twin's model error: a wearer 10 %
    heavier than planned, unmodelled friction), so that the simulated drives lag under load
    as the paper's robot did, most at the knees while standing up.
    """

    tracking_tolerance_m: float = 0.015
    tracking_tolerance_rad: float = 0.15
    loss_budget_s: float = 0.025
    console_timeout_s: float = 1.0
    watchdog_window_s: float = 0.05
    deadline_budget_s: float = 0.04
    stop_cycles: int = 5
    batch_s: float = 0.1
    simulate: bool = True
    start_pose: str = "standing"
    sim_load_scale: float = 1.1

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> SupervisorSettings:
        """Validate the ``supervisor`` table of a parsed file (absent: the defaults)."""
        section = data.get("supervisor", {})
        if not isinstance(section, Mapping):
            raise ConfigError("supervisor", "must be a table")
        known = {f.name: f for f in fields(cls)}
        values: dict[str, Any] = {}
        for key, value in section.items():
            if key not in known:
                raise ConfigError(
                    f"supervisor.{key}", f"unknown key (known keys: {', '.join(sorted(known))})"
                )
            default = getattr(cls, key)
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ConfigError(f"supervisor.{key}", f"must be true or false, got {value!r}")
            elif isinstance(default, int | float):
                if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
                    raise ConfigError(
                        f"supervisor.{key}", f"must be a positive number, got {value!r}"
                    )
                value = type(default)(value)
            elif not isinstance(value, str):
                raise ConfigError(f"supervisor.{key}", f"must be a string, got {value!r}")
            values[key] = value
        return cls(**values)


@dataclass(frozen=True)
class RobotConfiguration:
    """The whole configuration file: the bus layout and the supervisor's settings."""

    can: CanSettings
    supervisor: SupervisorSettings

    def __post_init__(self) -> None:
        # A master later than the drives' connection-loss time makes them quick-stop on
        # their own (0x6007) before the loop's own deadline check stops it in a controlled way.
        if self.supervisor.deadline_budget_s * 1000.0 >= self.can.rpdo_timeout_ms:
            raise ConfigError(
                "supervisor.deadline_budget_s",
                f"{self.supervisor.deadline_budget_s:g} s must be shorter than the drives' "
                f"connection-loss time can.rpdo_timeout_ms = {self.can.rpdo_timeout_ms} ms",
            )

    @classmethod
    def default(cls) -> RobotConfiguration:
        """The embedded default: the simulated robot on the default virtual buses at
        ``SIMULATED_RATE_HZ``. The layout carries the paper's 1 kHz within its bus budget,
        but the simulated drives run in the loop's own Python thread, and on a shared 2-core
        machine that thread sustains 250 Hz without missed deadlines (bench/can_cycle.py,
        docs/supervisor.md); a robot's configuration file sets its real rate."""
        return cls(CanSettings.default().with_rate(SIMULATED_RATE_HZ), SupervisorSettings())

    @classmethod
    def from_toml(cls, path: str | Path) -> RobotConfiguration:
        """Read and validate a configuration file (``[can]`` and ``[supervisor]``)."""
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as error:
            raise ConfigError(str(path), f"cannot read: {error}") from error
        unknown = sorted(set(data) - {"can", "supervisor"})
        if unknown:
            raise ConfigError(unknown[0], "unknown section (known: can, supervisor)")
        return cls(CanSettings.from_mapping(data), SupervisorSettings.from_mapping(data))
