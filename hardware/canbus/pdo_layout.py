"""The cyclic PDOs as the object dictionary maps them: which objects, in which order, how long.

Read from the dictionary's mapping objects (0x1600.., 0x1A00..) and communication objects
(0x1400.., 0x1800..), never written down twice: the master reads the EDS defaults, a
simulated drive reads what its own dictionary holds after configuration.

PDO 1 carries a whole command or status in one CAN FD frame; PDOs 2 and 3 the same objects
in two classic frames. With integrity (our drive profile) every PDO ends in the counter and
CRC objects (0x2001 receive side, 0x2002 transmit side); without it those entries are left
out of the mapping, which is how a drive without our profile is configured.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import canopen
from canopen.objectdictionary import datatypes

from hardware.canbus.dictionary import (
    COUNTER_SUBINDEX,
    CRC_SUBINDEX,
    RECEIVE_INTEGRITY,
    RPDO_COMMUNICATION,
    RPDO_MAPPING,
    TPDO_COMMUNICATION,
    TPDO_MAPPING,
    TRANSMIT_INTEGRITY,
)
from hardware.errors import MappingError

Direction = Literal["rx", "tx"]  # rx: RPDO, master -> drive; tx: TPDO, drive -> master
Protocol = Literal["classic", "fd"]

PDO_NUMBERS: dict[str, tuple[int, ...]] = {"fd": (1,), "classic": (2, 3)}
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
STRUCT_FORMATS = {
    datatypes.INTEGER8: "b",
    datatypes.INTEGER16: "h",
    datatypes.INTEGER32: "i",
    datatypes.UNSIGNED8: "B",
    datatypes.UNSIGNED16: "H",
    datatypes.UNSIGNED32: "I",
}
ValueReader = Callable[[int, int], int]


def fd_frame_length(data_length: int) -> int:
    """The CAN FD frame length (a valid DLC length) that holds ``data_length`` bytes."""
    for length in FD_LENGTHS:
        if length >= data_length:
            return length
    raise ValueError(f"{data_length} bytes do not fit a CAN FD frame (64 at most)")


@dataclass(frozen=True)
class MappedField:
    """One mapped object: index, subindex, size in bits, name and ``struct`` format."""

    index: int
    subindex: int
    bits: int
    name: str
    fmt: str


@dataclass(frozen=True)
class PdoLayout:
    """One PDO: its name ('RPDO1'), COB-ID, mapped fields and the frame length in bytes."""

    name: str
    cob_id: int
    fields: tuple[MappedField, ...]
    integrity: bool
    frame_length: int

    @property
    def data_length(self) -> int:
        """Mapped bytes (without FD padding)."""
        return sum(f.bits for f in self.fields) // 8

    @property
    def value_fields(self) -> tuple[MappedField, ...]:
        """The mapped objects other than the counter and the CRC."""
        return self.fields[:-2] if self.integrity else self.fields


def dictionary_defaults(od: canopen.ObjectDictionary) -> ValueReader:
    """A reader of the dictionary's default values (the EDS as written)."""

    def read(index: int, subindex: int) -> int:
        return int(od[index][subindex].default)

    return read


def _field(od: canopen.ObjectDictionary, pdo: str, entry: int) -> MappedField:
    index, subindex, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
    if index not in od:
        raise MappingError(pdo, f"maps 0x{index:04X}, which the dictionary lacks")
    obj = od[index]
    variable = obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[subindex]
    fmt = STRUCT_FORMATS.get(variable.data_type)
    if fmt is None or len(variable) != bits:
        raise MappingError(pdo, f"0x{index:04X}:{subindex} is not a {bits}-bit integer")
    return MappedField(index, subindex, bits, variable.name, fmt)


def read_layouts(
    od: canopen.ObjectDictionary,
    direction: Direction,
    protocol: Protocol,
    integrity: bool,
    read: ValueReader | None = None,
) -> tuple[PdoLayout, ...]:
    """The PDOs a drive uses in one direction on a bus of ``protocol``.

    ``read(index, subindex)`` gives the mapping values (the EDS defaults if omitted). With
    ``integrity`` every PDO must end in counter then CRC; without, those entries are dropped.
    """
    read = read or dictionary_defaults(od)
    communication, mapping, prefix, guard = (
        (RPDO_COMMUNICATION, RPDO_MAPPING, "RPDO", RECEIVE_INTEGRITY)
        if direction == "rx"
        else (TPDO_COMMUNICATION, TPDO_MAPPING, "TPDO", TRANSMIT_INTEGRITY)
    )
    layouts = []
    for number in PDO_NUMBERS[protocol]:
        name = f"{prefix}{number}"
        count = read(mapping + number - 1, 0)
        fields = [_field(od, name, read(mapping + number - 1, k)) for k in range(1, count + 1)]
        guards = [(f.index, f.subindex) for f in fields if f.index == guard]
        if integrity and guards[-2:] != [(guard, COUNTER_SUBINDEX), (guard, CRC_SUBINDEX)]:
            raise MappingError(name, "integrity needs the counter then the CRC as last entries")
        if integrity and (fields[-2].bits, fields[-1].bits) != (8, 8):
            raise MappingError(name, "counter and CRC must be 8 bits each")
        if not integrity:
            fields = [f for f in fields if f.index != guard]
        data_length = sum(f.bits for f in fields) // 8
        if protocol == "classic" and data_length > 8:
            raise MappingError(name, f"{data_length} bytes do not fit a classic CAN frame")
        cob_id = read(communication + number - 1, 1) & 0x7FF
        frame_length = data_length if protocol == "classic" else fd_frame_length(data_length)
        layouts.append(PdoLayout(name, cob_id, tuple(fields), integrity, frame_length))
    return tuple(layouts)
