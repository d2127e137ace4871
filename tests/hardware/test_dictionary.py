"""The drive's EDS as canopen parses it, and the PDO layouts read from it."""

from __future__ import annotations

import pytest

from hardware.canbus.dictionary import (
    ABORT_CONNECTION_OPTION,
    INTERPOLATION_PERIOD,
    interpolation_period,
    load_dictionary,
)
from hardware.canbus.pdo_layout import dictionary_defaults, fd_frame_length, read_layouts
from hardware.errors import MappingError


def test_canopen_parses_the_eds_with_node_ids() -> None:
    od = load_dictionary(7)
    assert od[0x1000].default == 0x00020192  # CiA 402 drive
    assert od[0x1800][1].default == 0x180 + 7
    assert od[0x1401][1].default == 0x80000000 | (0x300 + 7)  # classic PDOs disabled by default
    assert od[0x6502].default & 0x80  # cyclic synchronous position supported
    assert od[INTERPOLATION_PERIOD][1].default == 1 and od[INTERPOLATION_PERIOD][2].default == -3
    assert od[ABORT_CONNECTION_OPTION].default == 3  # quick stop on a lost master
    assert od[0x2002][1].pdo_mappable and od[0x2002][2].pdo_mappable


@pytest.mark.parametrize(
    ("protocol", "integrity", "rx", "tx"),
    [
        ("fd", True, [10], [14]),
        ("classic", True, [8, 4], [8, 8]),
        ("fd", False, [8], [12]),
        ("classic", False, [6, 2], [6, 6]),
    ],
)
def test_layouts_follow_the_mapping(protocol, integrity, rx, tx) -> None:
    od = load_dictionary(3)
    rx_layouts = read_layouts(od, "rx", protocol, integrity)
    tx_layouts = read_layouts(od, "tx", protocol, integrity)
    assert [p.data_length for p in rx_layouts] == rx
    assert [p.data_length for p in tx_layouts] == tx
    if protocol == "fd":
        assert [p.frame_length for p in tx_layouts] == [fd_frame_length(tx[0])]
    assert {f.index for p in tx_layouts for f in p.value_fields} == {
        0x6041,
        0x6064,
        0x606C,
        0x6077,
    }
    assert {f.index for p in rx_layouts for f in p.value_fields} == {0x6040, 0x607A, 0x60B2}


def test_a_status_needs_two_classic_frames_and_one_fd_frame() -> None:
    od = load_dictionary(1)
    assert len(read_layouts(od, "tx", "classic", True)) == 2
    assert len(read_layouts(od, "tx", "fd", True)) == 1


def test_integrity_entries_out_of_place_are_refused() -> None:
    od = load_dictionary(1)
    defaults = dictionary_defaults(od)

    def swapped(index: int, subindex: int) -> int:
        if index == 0x1A00 and subindex in (5, 6):  # CRC before counter
            return defaults(index, 11 - subindex)
        return defaults(index, subindex)

    with pytest.raises(MappingError, match="counter then the CRC"):
        read_layouts(od, "tx", "fd", True, swapped)


def test_interpolation_period_encoding() -> None:
    assert interpolation_period(0.001) == (1, -3)
    assert interpolation_period(0.004) == (4, -3)
    assert interpolation_period(0.002) == (2, -3)
