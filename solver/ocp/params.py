"""Validated parameter sets of the three motions, with defaults that solve.

Each set is a frozen dataclass checked on construction; :func:`parse_params` builds one from
a plain mapping (the job queue and the CLI) and refuses unknown keys. Durations in s, lengths
in m. Whether the motion is *physically* reachable (a step longer than the legs allow, a CoM
drop beyond the knee stroke) is decided when the problem is built and raises
:class:`~solver.errors.Infeasible`; here only the documented ranges are checked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal, get_args, get_origin, get_type_hints

from solver.errors import InvalidParameters

MotionKind = Literal["sit", "stand", "walk"]
Foot = Literal["right", "left"]
# A motion starts at a named posture (solver.model.postures) or at the robot's measured pose.
StartName = Literal["standing", "sitting", "measured"]
MEASURED = "measured"
JOINT_COUNT = 20  # independent joints, in ExoModel.joint_names order (paper Table II)

# field -> (lower, upper, unit); bounds inclusive. The time step's upper bound keeps fddp's
# Baumgarte contact loop stable (fddp_models.CONTACT_GAINS: spectral radius 0.64 at 0.05 s,
# 1.32 at 0.06 s; docs/ocp.md), so with the shortest phase (0.2 s) every phase has >= 4 knots.
MAX_TIME_STEP_S = 0.05
# Share of the wearer-plus-robot weight an overhead harness may carry (docs/wearer.md).
MAX_BODY_WEIGHT_SUPPORT = 0.8
MIN_DURATION_S, MAX_DURATION_S = 0.5, 10.0  # a sit's or stand's shortest and longest [s]
_RANGES: dict[str, tuple[float, float, str]] = {
    "duration_s": (MIN_DURATION_S, MAX_DURATION_S, "s"),
    "time_step_s": (0.005, MAX_TIME_STEP_S, "s"),
    "com_drop_m": (0.005, 0.5, "m"),
    "com_rise_m": (0.005, 0.5, "m"),
    "steps": (1, 20, "steps"),
    "step_length_m": (0.01, 1.0, "m"),
    "step_height_m": (0.0, 0.2, "m"),
    "support_duration_s": (0.2, 5.0, "s"),
    "swing_duration_s": (0.2, 5.0, "s"),
    "friction_coefficient": (0.1, 1.5, ""),
    "com_margin_m": (0.0, 0.05, "m"),
    "cop_margin_m": (0.0, 0.055, "m"),
    "friction_share": (0.1, 1.0, ""),
    "min_normal_force_n": (1.0, 150.0, "N"),
    "load_transfer_s": (0.0, 2.0, "s"),
    "spine_max_acceleration": (0.1, 100.0, "m/s^2 or rad/s^2"),
    "hip_max_acceleration": (0.1, 100.0, "rad/s^2"),
    "knee_max_acceleration": (0.1, 100.0, "m/s^2"),
    "ankle_max_acceleration": (0.1, 100.0, "rad/s^2"),
    "spine_max_jerk": (1.0, 5000.0, "m/s^3 or rad/s^3"),
    "hip_max_jerk": (1.0, 5000.0, "rad/s^3"),
    "knee_max_jerk": (1.0, 5000.0, "m/s^3"),
    "ankle_max_jerk": (1.0, 5000.0, "rad/s^3"),
    "body_weight_support": (0.0, MAX_BODY_WEIGHT_SUPPORT, ""),
}
# field -> what it means, for people: the therapist console shows it next to the field.
_HELP: dict[str, str] = {
    "duration_s": "How long the whole motion takes.",
    "time_step_s": "Interval between two solver nodes; shorter is smoother but slower to solve.",
    "com_drop_m": "How far the centre of mass is lowered (sitting is about 0.064 m).",
    "com_rise_m": "How far the centre of mass rises; empty rises to the standing posture.",
    "steps": "Number of steps, feet alternating.",
    "step_length_m": "Forward advance of the swinging foot per step.",
    "step_height_m": "Highest point of the swinging foot above the floor.",
    "support_duration_s": "Time with both feet on the floor before each swing.",
    "swing_duration_s": "Time one foot is in the air.",
    "first_foot": "Which foot swings first.",
    "friction_coefficient": "Friction between sole and floor (0.7: rubber on linoleum).",
    "com_margin_m": "How far inside the stance sole the centre of mass is kept during a swing.",
    "cop_margin_m": "How far the centre of pressure stays from every sole edge.",
    "friction_share": "Share of the friction coefficient a sole may use before it could slip.",
    "min_normal_force_n": "Least load a sole on the floor carries (outside the load transfer).",
    "load_transfer_s": "Time over which the load moves off a foot before it lifts, and back on.",
    "spine_max_acceleration": "Comfort bound on the spine's acceleration.",
    "hip_max_acceleration": "Comfort bound on the hip joints' acceleration.",
    "knee_max_acceleration": "Comfort bound on the knee stroke's acceleration.",
    "ankle_max_acceleration": "Comfort bound on the ankle joints' acceleration.",
    "spine_max_jerk": "Comfort bound on the spine's jerk (how fast its acceleration changes).",
    "hip_max_jerk": "Comfort bound on the hip joints' jerk.",
    "knee_max_jerk": "Comfort bound on the knee stroke's jerk.",
    "ankle_max_jerk": "Comfort bound on the ankle joints' jerk.",
    "start": "Where the motion starts: a named posture, or where the robot is now (measured).",
    "body_weight_support": (
        "Share of the patient-plus-robot weight the overhead harness carries (0: none)."
    ),
}
# Fields the service fills, not a person: no form field, no CLI option (parameter_specs).
SERVICE_SET = frozenset({"start_joints_rad"})
_OPTIONAL = frozenset({"com_rise_m"})  # the only fields that may be None (see StandParams)
MIN_KNOTS_PER_PHASE = 4
# Memory grows linearly with the knots (about 1.6 MB per knot in Crocoddyl, more in the casadi
# transcription); 600 knots is 3x the default walk and stays below 1 GB.
MAX_KNOTS = 600


def knots_of(duration_s: float, time_step_s: float) -> int:
    """Number of shooting intervals of a phase: ``round(duration / time step)``."""
    return round(duration_s / time_step_s)


def _check_range(name: str, value: Any) -> None:
    lower, upper, unit = _RANGES[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidParameters(name, f"must be a finite number, got {value!r}")
    if not lower <= value <= upper:
        raise InvalidParameters(
            name, f"{value:g} {unit} is outside [{lower:g}, {upper:g}] {unit}".replace("  ", " ")
        )


class _Validated:
    """Range-checks every numeric field named in ``_RANGES`` after construction."""

    kind: ClassVar[MotionKind]

    def __post_init__(self) -> None:
        for item in fields(self):  # type: ignore[arg-type]
            value = getattr(self, item.name)
            if item.name in _RANGES and not (value is None and item.name in _OPTIONAL):
                _check_range(item.name, value)

    def _check_knots(self, name: str, duration_s: float) -> None:
        knots = knots_of(duration_s, self.time_step_s)  # type: ignore[attr-defined]
        if knots < MIN_KNOTS_PER_PHASE:
            raise InvalidParameters(
                name,
                f"{duration_s:g} s is only {knots} time steps of "
                f"{self.time_step_s:g} s; need at least "  # type: ignore[attr-defined]
                f"{MIN_KNOTS_PER_PHASE}",
            )

    def _check_total_knots(self, name: str, knots: int, how: str) -> None:
        if knots > MAX_KNOTS:
            raise InvalidParameters(
                name,
                f"the motion would have {knots} time steps ({how}); "
                f"at most {MAX_KNOTS} are allowed, use a longer "
                "time_step_s or a shorter motion",
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of the parameters (JSON-ready)."""
        return {item.name: getattr(self, item.name) for item in fields(self)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class MotionLimits(_Validated):
    """Balance margins and comfort limits every motion honours (docs/ocp.md, "Margins").

    cop_margin_m: distance [m] the centre of pressure of a loaded sole keeps from every sole
    edge; friction_share: share of the friction coefficient the tangential force may use
    [-]; min_normal_force_n: smallest normal force [N] of a sole in contact outside the
    load-transfer ramps of a walk; <group>_max_acceleration and <group>_max_jerk: bounds on
    |joint acceleration| [rad/s^2; m/s^2 for the knee stroke and the spine translations]
    and |joint jerk| [rad/s^3; m/s^3] per joint group (spine, hip, knee, ankle);
    body_weight_support: share [-] of the wearer-plus-robot weight an overhead harness
    carries at the pelvis (:mod:`solver.model.harness`, docs/wearer.md).
    """

    cop_margin_m: float = 0.03
    friction_share: float = 0.6
    min_normal_force_n: float = 20.0
    spine_max_acceleration: float = 2.0
    hip_max_acceleration: float = 4.0
    knee_max_acceleration: float = 1.0
    ankle_max_acceleration: float = 4.0
    spine_max_jerk: float = 40.0
    hip_max_jerk: float = 60.0
    knee_max_jerk: float = 15.0
    ankle_max_jerk: float = 60.0
    body_weight_support: float = 0.0

    def max_acceleration(self, group: str) -> float:
        """Acceleration bound of a joint group, in rad/s^2 or m/s^2."""
        return float(getattr(self, f"{group}_max_acceleration"))

    def max_jerk(self, group: str) -> float:
        """Jerk bound of a joint group, in rad/s^3 or m/s^3."""
        return float(getattr(self, f"{group}_max_jerk"))


@dataclass(frozen=True)
class StartFrom(_Validated):
    """Where a motion starts (docs/ocp.md, "Start").

    start: a named posture (both soles flat on the floor) or ``"measured"``, the robot's
    pose when the motion is planned; start_joints_rad: with ``"measured"``, the 20
    independent joints [rad; m for the knees and the spine translations] in
    ``ExoModel.joint_names`` order, which the service reads from the hardware supervisor
    (both soles on the floor: the base is placed on them).
    """

    start: StartName = "standing"
    start_joints_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.start not in get_args(StartName):
            raise InvalidParameters(
                "start", f"must be one of {', '.join(get_args(StartName))}, got {self.start!r}"
            )
        joints = self.start_joints_rad
        if self.start == MEASURED and joints is None:
            raise InvalidParameters(
                "start",
                "'measured' needs the robot's joint pose (start_joints_rad), which the "
                "service reads from the hardware supervisor when the motion is planned",
            )
        if self.start != MEASURED and joints is not None:
            raise InvalidParameters(
                "start_joints_rad", f"given only with start 'measured', not {self.start!r}"
            )
        if joints is not None:
            values = tuple(joints)
            if len(values) != JOINT_COUNT or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in values
            ):
                raise InvalidParameters(
                    "start_joints_rad", f"must be {JOINT_COUNT} finite numbers, got {joints!r}"
                )
            object.__setattr__(self, "start_joints_rad", tuple(float(v) for v in values))


class _SinglePhase(_Validated):
    """A motion of one phase of ``duration_s`` [s] sampled every ``time_step_s`` [s]."""

    duration_s: float
    time_step_s: float

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_knots("duration_s", self.duration_s)
        self._check_total_knots(
            "duration_s",
            knots_of(self.duration_s, self.time_step_s),
            f"{self.duration_s:g} s / {self.time_step_s:g} s",
        )


@dataclass(frozen=True)
class SitParams(StartFrom, MotionLimits, _SinglePhase):
    """Sitting (paper Sec. III-C-1): one phase from ``standing``, CoM lowered by ``com_drop_m``.

    duration_s: phase length in [s]; time_step_s: shooting interval in [s];
    com_drop_m: requested CoM descent in [m] (the ``sitting`` posture is about 0.064 m);
    friction_coefficient: Coulomb coefficient of the sole on the floor [-].
    """

    kind: ClassVar[MotionKind] = "sit"
    duration_s: float = 1.5
    time_step_s: float = 0.03
    com_drop_m: float = 0.06
    friction_coefficient: float = 0.7


@dataclass(frozen=True)
class StandParams(StartFrom, MotionLimits, _SinglePhase):
    """Standing (paper Sec. III-C-1): one phase from ``sitting`` back to ``standing``.

    com_rise_m: CoM ascent in [m]; None rises to the ``standing`` posture's CoM height.
    Other fields as :class:`SitParams`.
    """

    kind: ClassVar[MotionKind] = "stand"
    duration_s: float = 1.5
    time_step_s: float = 0.03
    com_rise_m: float | None = None
    friction_coefficient: float = 0.7
    start: StartName = "sitting"


@dataclass(frozen=True)
class WalkParams(StartFrom, MotionLimits):
    """Static walk (paper Sec. III-C-2): ``steps`` steps, each a support then a swing phase.

    steps: number of steps, feet alternating from ``first_foot``; step_length_m: forward
    advance of the swinging foot per step in [m]; step_height_m: swing-foot apex above the
    floor in [m]; support_duration_s / swing_duration_s: phase lengths in [s]; com_margin_m:
    how far inside the stance sole the CoM is placed for a swing, in [m]; load_transfer_s:
    time [s] over which a sole's normal force ramps down to zero before it lifts and up from
    zero after it lands (at most half a support phase). Margins and comfort limits as
    :class:`MotionLimits`.
    """

    kind: ClassVar[MotionKind] = "walk"
    steps: int = 4
    step_length_m: float = 0.10
    step_height_m: float = 0.03
    support_duration_s: float = 1.2
    swing_duration_s: float = 0.8
    time_step_s: float = 0.05
    first_foot: Foot = "left"
    friction_coefficient: float = 0.7
    com_margin_m: float = 0.03
    load_transfer_s: float = 0.3

    def __post_init__(self) -> None:
        if isinstance(self.steps, bool) or not isinstance(self.steps, int):
            raise InvalidParameters("steps", f"must be an integer, got {self.steps!r}")
        if self.first_foot not in ("right", "left"):
            raise InvalidParameters(
                "first_foot", f"must be 'right' or 'left', got {self.first_foot!r}"
            )
        super().__post_init__()
        self._check_knots("support_duration_s", self.support_duration_s)
        self._check_knots("swing_duration_s", self.swing_duration_s)
        if 2.0 * self.load_transfer_s > self.support_duration_s:
            raise InvalidParameters(
                "load_transfer_s",
                f"{self.load_transfer_s:g} s ramps down and up within one support phase of "
                f"{self.support_duration_s:g} s; at most half of it is allowed",
            )
        support = knots_of(self.support_duration_s, self.time_step_s)
        swing = knots_of(self.swing_duration_s, self.time_step_s)
        self._check_total_knots(
            "steps",
            self.steps * (support + swing) + support,
            f"{self.steps} x ({support} + {swing}) + {support}",
        )


Params = SitParams | StandParams | WalkParams
PARAMS_OF: dict[str, type[SitParams] | type[StandParams] | type[WalkParams]] = {
    "sit": SitParams,
    "stand": StandParams,
    "walk": WalkParams,
}


def parse_params(kind: str, values: Mapping[str, Any]) -> Params:
    """Validated parameter set of motion ``kind`` from a mapping; defaults fill the gaps.

    Raises InvalidParameters for an unknown kind, an unknown key or a value out of range.
    """
    if kind not in PARAMS_OF:
        raise InvalidParameters("kind", f"unknown motion {kind!r}; known: {', '.join(PARAMS_OF)}")
    cls = PARAMS_OF[kind]
    known = tuple(item.name for item in fields(cls))
    for key in values:
        if key not in known:
            raise InvalidParameters(
                key, f"unknown parameter for {kind!r}; known: {', '.join(known)}"
            )
    return cls(**dict(values))


@dataclass(frozen=True)
class ParameterSpec:
    """What a form needs to ask for one motion parameter.

    kind: "number", "integer", "choice" or "text"; default: the dataclass default (None for an
    optional field left empty); lower/upper: the inclusive range (None for choices); unit:
    SI unit of the value ("" when dimensionless); choices: allowed values of a choice;
    optional: whether the field may be left empty.
    """

    name: str
    kind: Literal["number", "integer", "choice", "text"]
    default: Any
    lower: float | None
    upper: float | None
    unit: str
    help: str
    choices: tuple[str, ...] = ()
    optional: bool = False


def _spec_of(name: str, annotation: Any, default: Any) -> ParameterSpec:
    options = tuple(a for a in get_args(annotation) if a is not type(None))
    optional = type(None) in get_args(annotation)
    base = options[0] if optional and len(options) == 1 else annotation
    help_text = _HELP.get(name, "")
    if get_origin(base) is Literal:
        choices = tuple(str(c) for c in get_args(base))
        return ParameterSpec(name, "choice", default, None, None, "", help_text, choices, optional)
    if base is str:
        return ParameterSpec(name, "text", default, None, None, "", help_text, (), optional)
    lower, upper, unit = _RANGES.get(name, (None, None, ""))
    kind = "integer" if base is int else "number"
    return ParameterSpec(name, kind, default, lower, upper, unit, help_text, (), optional)


def parameter_specs(kind: str) -> tuple[ParameterSpec, ...]:
    """Name, type, default, range, unit and help of every parameter of motion ``kind``,
    in dataclass order: read from the dataclass and ``_RANGES``, so a new field appears.

    Raises InvalidParameters for an unknown kind.
    """
    if kind not in PARAMS_OF:
        raise InvalidParameters("kind", f"unknown motion {kind!r}; known: {', '.join(PARAMS_OF)}")
    cls = PARAMS_OF[kind]
    hints = get_type_hints(cls)
    return tuple(
        _spec_of(item.name, hints[item.name], item.default)
        for item in fields(cls)
        if item.name not in SERVICE_SET
    )
