"""Codecs: round trips and refusals (hypothesis), CRC, and byte equality with canopen."""

from __future__ import annotations

import math

import canopen
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.canbus.codec import (
    COMMAND_OBJECTS,
    INT16_MAX,
    INT32_MAX,
    STATUS_OBJECTS,
    PdoCodec,
    force_units,
    position_counts,
)
from hardware.canbus.dictionary import load_dictionary
from hardware.canbus.integrity import crc8, crc8_start
from hardware.canbus.pdo_layout import read_layouts
from hardware.canbus.scaling import axis_scaling
from hardware.errors import ValueOutOfRange
from solver.model.limits import actuators

SPECS = actuators()
spec_index = st.integers(0, len(SPECS) - 1)


@given(spec_index, st.floats(-1.0, 1.0))
def test_every_encodable_position_round_trips(i: int, share: float) -> None:
    scaling = axis_scaling(SPECS[i])
    value = share * (INT32_MAX - 1) / scaling.counts_per_unit
    counts = position_counts("x", value, scaling)
    assert abs(counts / scaling.counts_per_unit - value) <= 0.5 / scaling.counts_per_unit


@given(spec_index, st.floats(-1.0, 1.0))
def test_every_encodable_force_round_trips(i: int, share: float) -> None:
    scaling = axis_scaling(SPECS[i])
    value = share * (INT16_MAX - 1) * scaling.force_per_unit
    units = force_units("f", value, scaling)
    assert abs(units * scaling.force_per_unit - value) <= 0.5 * scaling.force_per_unit + 1e-12


outside = st.one_of(
    st.floats(1.0, 1e12),
    st.floats(-1e12, -1.0),
)


@given(spec_index, outside)
def test_every_out_of_range_position_is_refused(i: int, factor: float) -> None:
    scaling = axis_scaling(SPECS[i])
    value = math.copysign((INT32_MAX + 2) / scaling.counts_per_unit, factor) * abs(factor)
    with pytest.raises(ValueOutOfRange) as error:
        position_counts("spine.target_position", value, scaling)
    assert error.value.field == "spine.target_position" and error.value.unit == scaling.unit


@given(spec_index, outside)
def test_every_out_of_range_force_is_refused(i: int, factor: float) -> None:
    scaling = axis_scaling(SPECS[i])
    value = math.copysign((INT16_MAX + 2) * scaling.force_per_unit, factor) * abs(factor)
    with pytest.raises(ValueOutOfRange):
        force_units("f", value, scaling)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused(value: float) -> None:
    scaling = axis_scaling(SPECS[9])
    with pytest.raises(ValueOutOfRange):
        position_counts("x", value, scaling)
    with pytest.raises(ValueOutOfRange):
        force_units("f", value, scaling)


def _codecs(protocol: str, integrity: bool) -> list[PdoCodec]:
    od = load_dictionary(10)
    return [PdoCodec(p, COMMAND_OBJECTS) for p in read_layouts(od, "rx", protocol, integrity)] + [
        PdoCodec(p, STATUS_OBJECTS) for p in read_layouts(od, "tx", protocol, integrity)
    ]


status = st.tuples(
    st.integers(0, 0xFFFF),
    st.integers(-(2**31), 2**31 - 1),
    st.integers(-(2**31), 2**31 - 1),
    st.integers(-(2**15), 2**15 - 1),
)
command = st.tuples(
    st.integers(0, 0xFFFF), st.integers(-(2**31), 2**31 - 1), st.integers(-(2**15), 2**15 - 1)
)


@settings(max_examples=60)
@given(
    st.sampled_from([("fd", True), ("classic", True), ("fd", False), ("classic", False)]),
    command,
    status,
    st.integers(0, 255),
)
def test_pdo_codecs_round_trip(profile, cmd, stat, counter: int) -> None:
    for codec in _codecs(*profile):
        values = cmd if len(codec.pick) and codec.layout.name.startswith("RPDO") else stat
        data = codec.encode(values, counter)
        assert len(data) == codec.length
        decoded = codec.decode(data)
        assert list(decoded[: len(codec.pick)]) == [values[k] for k in codec.pick]
        if codec.integrity:
            assert decoded[-1] == counter and data[codec.crc_offset] == codec.crc(data)


@settings(max_examples=80)
@given(status, st.integers(0, 13), st.integers(1, 255))
def test_the_crc_catches_every_corrupted_byte(stat, byte: int, mask: int) -> None:
    (codec,) = [c for c in _codecs("fd", True) if c.layout.name == "TPDO1"]
    data = bytearray(codec.encode(stat, 1))
    data[byte] ^= mask
    assert data[codec.crc_offset] != codec.crc(data)


def test_crc8_is_sae_j1850() -> None:
    # the standard check value of CRC-8/SAE-J1850 over "123456789" is 0x4B
    assert crc8(0xFF, b"123456789", 9) == 0x4B
    assert crc8_start(0x185) != crc8_start(0x186)  # the data ID separates drives


def _bitwise_crc8(data: bytes) -> int:
    """CRC-8/SAE-J1850 bit by bit from its definition (poly 0x1D, init 0xFF, xor 0xFF)."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


@settings(max_examples=60)
@given(
    st.sampled_from([("fd", True), ("classic", True)]),
    st.integers(1, 20),
    st.binary(min_size=16, max_size=16),
)
def test_the_codec_crc_is_the_bitwise_crc_of_data_id_and_bytes(profile, node, data) -> None:
    """Every PDO's CRC, as the codecs compute it, is the bit-by-bit CRC-8/SAE-J1850 over the
    COB-ID (little endian) and the bytes before the CRC: the protocol's bytes unchanged."""
    od = load_dictionary(node)
    for direction, objects in (("rx", COMMAND_OBJECTS), ("tx", STATUS_OBJECTS)):
        for layout in read_layouts(od, direction, *profile):
            codec = PdoCodec(layout, objects)
            frame = data[: codec.length]
            expected = _bitwise_crc8(
                layout.cob_id.to_bytes(2, "little") + frame[: codec.crc_offset]
            )
            assert codec.crc(frame) == expected
            assert crc8(crc8_start(layout.cob_id), frame, codec.crc_offset) == expected


@settings(max_examples=40)
@given(st.sampled_from(["fd", "classic"]), st.booleans(), command, status, st.integers(0, 255))
def test_fast_path_bytes_equal_canopen_pdo_bytes(protocol, integrity, cmd, stat, counter) -> None:
    """canopen's own PdoMap, from the same EDS, gives the same bytes as our codecs."""
    node_id = 4
    od = load_dictionary(node_id)
    node = canopen.LocalNode(node_id, od)
    canopen.Network().add_node(node)
    for pdos, direction, values, objects in (
        (node.rpdo, "rx", cmd, COMMAND_OBJECTS),
        (node.tpdo, "tx", stat, STATUS_OBJECTS),
    ):
        pdos.read(from_od=True)
        for layout in read_layouts(od, direction, protocol, integrity):
            codec = PdoCodec(layout, objects)
            ours = codec.encode(values, counter)
            pdo = pdos.map[int(layout.name[-1])]
            if not integrity:
                pdo.clear()
                for field in layout.fields:
                    pdo.add_variable(field.index, field.subindex)
            by_index = dict(zip(objects, values, strict=True))
            for variable in pdo.map:
                if variable.index in by_index:
                    variable.raw = by_index[variable.index]
                elif variable.subindex == 1:
                    variable.raw = counter
                else:
                    variable.raw = ours[codec.crc_offset]
            theirs = bytes(pdo.data)
            assert ours[: len(theirs)] == theirs
            assert set(ours[len(theirs) :]) <= {0}  # FD padding
