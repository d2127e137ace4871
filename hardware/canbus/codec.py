"""Precompiled ``struct`` codecs of the cyclic PDOs, and the SI <-> drive unit conversions.

A command is the vector (controlword, target position [counts], torque offset [per mille])
and a status (statusword, position actual [counts], velocity actual [counts/s], torque
actual [per mille]); each PDO of a drive carries the part of that vector its mapping lists
(:attr:`PdoCodec.pick`). Encoding packs into a preallocated buffer and returns it as
``bytes``, the payload of a :class:`hardware.canbus.frame.Frame` (cheap to deep-copy on
python-can's virtual bus). The CRC is ``integrity.crc8``'s table loop in C
(:mod:`hardware.canbus.crc8_c`): the Python loop took 6.4k instructions for a 13-byte status
(callgrind) and every variant of it in Python was slower still; ``seal`` writes the CRC and
returns the payload in one call.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from operator import itemgetter

from hardware.canbus.crc8_c import native_crc
from hardware.canbus.dictionary import (
    CONTROLWORD,
    POSITION_ACTUAL,
    STATUSWORD,
    TARGET_POSITION,
    TORQUE_ACTUAL,
    TORQUE_OFFSET,
    VELOCITY_ACTUAL,
)
from hardware.canbus.integrity import crc8_start
from hardware.canbus.pdo_layout import PdoLayout
from hardware.canbus.scaling import AxisScaling
from hardware.errors import MappingError, ValueOutOfRange

COMMAND_OBJECTS = (CONTROLWORD, TARGET_POSITION, TORQUE_OFFSET)
STATUS_OBJECTS = (STATUSWORD, POSITION_ACTUAL, VELOCITY_ACTUAL, TORQUE_ACTUAL)

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
INT16_MIN, INT16_MAX = -(2**15), 2**15 - 1


def _picker(pick: tuple[int, ...]) -> Callable[[Sequence[int]], tuple[int, ...]]:
    """The values a PDO carries, as a tuple, out of the whole command or status vector."""
    if len(pick) == 1:
        k = pick[0]
        return lambda values: (values[k],)
    return itemgetter(*pick)


class PdoCodec:
    """Encoder / checker / decoder of one PDO, precompiled from its layout."""

    def __init__(self, layout: PdoLayout, objects: Sequence[int]) -> None:
        self.layout = layout
        self.cob_id = layout.cob_id
        self.length = layout.frame_length
        self.integrity = layout.integrity
        unknown = [f.index for f in layout.value_fields if f.index not in objects]
        if unknown:
            raise MappingError(layout.name, f"maps objects we do not stream: {unknown}")
        self.pick = tuple(objects.index(f.index) for f in layout.value_fields)
        self._picked = _picker(self.pick)
        # the hot paths copy a contiguous pick as one slice: vector[first:stop]; None if the
        # mapping picks objects out of order (then the values go one by one)
        contiguous = bool(self.pick) and self.pick == tuple(
            range(self.pick[0], self.pick[0] + len(self.pick))
        )
        self.first = self.pick[0] if contiguous else None
        self.stop = self.pick[0] + len(self.pick) if contiguous else None
        fmt = "<" + "".join(f.fmt for f in layout.value_fields) + ("B" if self.integrity else "")
        self._struct = struct.Struct(fmt)
        self.pack_into = self._struct.pack_into
        # decode(data): the mapped values in mapping order, then the counter if integrity is on
        self.decode = self._struct.unpack_from
        self.crc_offset = self._struct.size
        self.crc_start = crc8_start(self.cob_id)
        self.buffer = bytearray(self.length)  # encode packs here
        native = native_crc()
        # public, as the struct and the buffer: the hot paths (the master's send, the
        # simulated drives) inline encode for a PDO that carries a whole vector
        self.crc8, self.seal = native.crc8, native.seal

    def encode(self, values: Sequence[int], counter: int) -> bytes:
        """The frame data: the picked ``values`` (drive units), the counter and the CRC,
        zero-padded to the frame length."""
        buffer = self.buffer
        if self.integrity:
            self.pack_into(buffer, 0, *self._picked(values), counter)
            return self.seal(buffer, self.crc_start, self.crc_offset)
        self.pack_into(buffer, 0, *self._picked(values))
        return bytes(buffer)

    def crc(self, data: bytes | bytearray) -> int:
        """The CRC the frame should carry (``integrity.crc8`` over the bytes before it)."""
        return self.crc8(self.crc_start, data, self.crc_offset)


def position_counts(field: str, value: float, scaling: AxisScaling) -> int:
    """A position [m or rad] (or velocity [m/s, rad/s]) in INT32 counts; refused if not."""
    try:
        counts = round(value * scaling.counts_per_unit)
    except (ValueError, OverflowError):
        counts = None
    if counts is None or not INT32_MIN <= counts <= INT32_MAX:
        bound = INT32_MAX / scaling.counts_per_unit
        raise ValueOutOfRange(field, value, -bound, bound, scaling.unit)
    return counts


def force_units(field: str, value: float, scaling: AxisScaling) -> int:
    """A force [N] or torque [Nm] in INT16 per mille of the rated value; refused if not."""
    try:
        units = round(value / scaling.force_per_unit)
    except (ValueError, OverflowError):
        units = None
    if units is None or not INT16_MIN <= units <= INT16_MAX:
        bound = INT16_MAX * scaling.force_per_unit
        raise ValueOutOfRange(field, value, -bound, bound, scaling.force_unit)
    return units
