"""The one exception tree of ``hardware``: configuration, codec and bring-up errors, and the
link faults the cyclic exchange reports.

Link faults (:class:`LinkFault` and its subclasses) are *reported*, not raised: the cyclic
exchange returns them per cycle and counts them, and the supervisor decides the reaction.
Each carries what is needed to debug it (drive, COB-ID, the received and expected values).
"""

from __future__ import annotations


class HardwareError(Exception):
    """Base class of every error raised or reported by ``hardware``."""


class ConfigError(HardwareError):
    """A CAN settings file or mapping is invalid; ``key`` is the dotted path of the culprit."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(f"{key}: {reason}")
        self.key = key
        self.reason = reason


class BusOverloaded(HardwareError):
    """A bus of the layout exceeds the bus-load budget at the configured rate."""

    def __init__(self, bus: str, load: float, limit: float, rate_hz: float) -> None:
        super().__init__(
            f"bus {bus!r} is loaded {load:.1%} at {rate_hz:g} Hz, above the {limit:.0%} budget"
        )
        self.bus = bus
        self.load = load
        self.limit = limit
        self.rate_hz = rate_hz


class ValueOutOfRange(HardwareError):
    """A physical value does not fit its PDO field (after scaling to drive units)."""

    def __init__(self, field: str, value: float, lower: float, upper: float, unit: str) -> None:
        super().__init__(
            f"{field} = {value!r} {unit} is outside the encodable range "
            f"[{lower:g}, {upper:g}] {unit}"
        )
        self.field = field
        self.value = value
        self.lower = lower
        self.upper = upper
        self.unit = unit


class MappingError(HardwareError):
    """The PDO mapping of the object dictionary does not fit our drive profile."""

    def __init__(self, pdo: str, reason: str) -> None:
        super().__init__(f"{pdo}: {reason}")
        self.pdo = pdo
        self.reason = reason


class BringUpFailed(HardwareError):
    """A drive did not answer or refused a step of the bring-up (NMT, SDO, CiA 402)."""

    def __init__(self, drive: str, step: str, reason: str) -> None:
        super().__init__(f"drive {drive!r}: {step}: {reason}")
        self.drive = drive
        self.step = step
        self.reason = reason


class RecordingFailed(HardwareError):
    """The BLF recording of ``path`` is incomplete: its writer process failed or stopped
    early; ``recorded`` frames were handed to it, ``written`` reached the file (None: unknown)."""

    def __init__(self, path: str, reason: str, recorded: int, written: int | None) -> None:
        super().__init__(
            f"recording {path}: {reason} ({recorded} frames recorded, {written} written)"
        )
        self.path = path
        self.reason = reason
        self.recorded = recorded
        self.written = written


class LinkFault(HardwareError):
    """A fault seen by a receiver on the bus (reported per cycle and counted, not raised)."""

    drive: str | None = None


class UnexpectedFrame(LinkFault):
    """A frame whose COB-ID no drive of this bus sends in cyclic operation."""

    def __init__(self, bus: str, cob_id: int, length: int) -> None:
        super().__init__(f"bus {bus!r}: unexpected frame 0x{cob_id:03X} ({length} bytes)")
        self.bus = bus
        self.cob_id = cob_id
        self.length = length


class WrongLength(LinkFault):
    """A cyclic frame with the expected COB-ID but not the length its PDO mapping gives."""

    def __init__(self, drive: str, cob_id: int, expected: int, received: int) -> None:
        super().__init__(
            f"drive {drive!r}: frame 0x{cob_id:03X} has {received} bytes, expected {expected}"
        )
        self.drive = drive
        self.cob_id = cob_id
        self.expected = expected
        self.received = received


class CrcMismatch(LinkFault):
    """The CRC-8 of a cyclic frame does not match its data (corruption or masquerade)."""

    def __init__(self, drive: str, cob_id: int, expected: int, received: int, data: bytes) -> None:
        super().__init__(
            f"drive {drive!r}: frame 0x{cob_id:03X} CRC 0x{received:02X}, computed "
            f"0x{expected:02X} over {data.hex()}"
        )
        self.drive = drive
        self.cob_id = cob_id
        self.expected = expected
        self.received = received
        self.data = data


class CounterError(LinkFault):
    """The sequence counter did not advance by 1..max_delta (``kind``: repeated or jumped).

    ``jumped`` covers reordering (the counter going back wraps to a large delta) and the loss
    of more than ``max_delta - 1`` frames in a row.
    """

    def __init__(
        self, drive: str, cob_id: int, previous: int, received: int, max_delta: int
    ) -> None:
        delta = (received - previous) & 0xFF
        self.kind = "repeated" if delta == 0 else "jumped"
        super().__init__(
            f"drive {drive!r}: frame 0x{cob_id:03X} counter {previous} -> {received} "
            f"({self.kind}, allowed advance 1..{max_delta})"
        )
        self.drive = drive
        self.cob_id = cob_id
        self.previous = previous
        self.received = received
        self.max_delta = max_delta


class MissingFrame(LinkFault):
    """An expected cyclic frame did not arrive within its cycle (lost or late)."""

    def __init__(self, drive: str, cob_id: int, cycle: int) -> None:
        super().__init__(f"drive {drive!r}: frame 0x{cob_id:03X} missing in cycle {cycle}")
        self.drive = drive
        self.cob_id = cob_id
        self.cycle = cycle


class LateFrame(LinkFault):
    """A second frame of the same PDO in one cycle: the earlier one was delayed."""

    def __init__(self, drive: str, cob_id: int, cycle: int) -> None:
        super().__init__(f"drive {drive!r}: frame 0x{cob_id:03X} twice in cycle {cycle}")
        self.drive = drive
        self.cob_id = cob_id
        self.cycle = cycle


class DriveStateMismatch(LinkFault):
    """The CiA 402 state in the statusword is not the one the master's controlword asks for."""

    def __init__(self, drive: str, expected: str, actual: str, statusword: int) -> None:
        super().__init__(
            f"drive {drive!r}: state {actual} (statusword 0x{statusword:04X}), expected {expected}"
        )
        self.drive = drive
        self.expected = expected
        self.actual = actual
        self.statusword = statusword


class FollowingErrorReported(LinkFault):
    """The drive sets statusword bit 13: its following error exceeds 0x6065."""

    def __init__(self, drive: str, statusword: int) -> None:
        super().__init__(f"drive {drive!r}: following error (statusword 0x{statusword:04X})")
        self.drive = drive
        self.statusword = statusword


class InternalLimitActive(LinkFault):
    """The drive sets statusword bit 11: a force/torque or velocity limit saturates it."""

    def __init__(self, drive: str, statusword: int) -> None:
        super().__init__(f"drive {drive!r}: internal limit active (statusword 0x{statusword:04X})")
        self.drive = drive
        self.statusword = statusword


class EmergencyReceived(LinkFault):
    """An EMCY message (CiA 301): error code, error register and 5 manufacturer bytes."""

    def __init__(self, drive: str, code: int, register: int, data: bytes) -> None:
        super().__init__(
            f"drive {drive!r}: EMCY 0x{code:04X} register 0x{register:02X} data {data.hex()}"
        )
        self.drive = drive
        self.code = code
        self.register = register
        self.data = data


class HeartbeatTimeout(LinkFault):
    """No heartbeat from a drive within the consumer time (reported once per episode)."""

    def __init__(self, drive: str, silent_s: float, timeout_s: float) -> None:
        super().__init__(
            f"drive {drive!r}: no heartbeat for {silent_s * 1e3:.1f} ms "
            f"(consumer time {timeout_s * 1e3:.1f} ms)"
        )
        self.drive = drive
        self.silent_s = silent_s
        self.timeout_s = timeout_s


class NmtStateChanged(LinkFault):
    """A heartbeat reports an NMT state other than OPERATIONAL (0x05)."""

    def __init__(self, drive: str, state: int) -> None:
        super().__init__(f"drive {drive!r}: heartbeat reports NMT state 0x{state:02X}")
        self.drive = drive
        self.state = state


class BusErrorPassive(LinkFault):
    """A controller on the bus went error-passive (error frame or bus state)."""

    def __init__(self, bus: str, detail: str) -> None:
        super().__init__(f"bus {bus!r}: error passive ({detail})")
        self.bus = bus
        self.detail = detail


class BusOff(LinkFault):
    """A controller on the bus went bus-off (error frame or bus state)."""

    def __init__(self, bus: str, detail: str) -> None:
        super().__init__(f"bus {bus!r}: bus off ({detail})")
        self.bus = bus
        self.detail = detail


class SendFailed(LinkFault):
    """python-can refused to send a frame (e.g. the controller is bus-off)."""

    def __init__(self, bus: str, cob_id: int, error: Exception) -> None:
        super().__init__(f"bus {bus!r}: sending 0x{cob_id:03X} failed: {error}")
        self.bus = bus
        self.cob_id = cob_id
        self.error = error
