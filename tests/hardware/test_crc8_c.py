"""The CRC-8 in C (crc8.c) gives the reference's bytes, refuses what it cannot do, and its
compiled module is cached, verified and rebuilt like the hybrid model's library."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.canbus import crc8_c
from hardware.canbus.crc8_c import native_crc
from hardware.canbus.integrity import crc8, crc8_start
from solver.native.library import verified

NATIVE = native_crc()


def test_the_check_value_of_crc8_sae_j1850() -> None:
    assert NATIVE.crc8(0xFF, b"123456789", 9) == 0x4B
    assert NATIVE.crc8(0xFF, bytearray(b"123456789xyz"), 9) == 0x4B


@settings(max_examples=300)
@given(st.integers(0, 255), st.binary(max_size=64), st.data())
def test_c_and_python_crc_agree_on_random_payloads(start: int, data: bytes, draw) -> None:
    length = draw.draw(st.integers(0, len(data)))
    assert NATIVE.crc8(start, data, length) == crc8(start, data, length)
    assert NATIVE.crc8(start, memoryview(data), length) == crc8(start, data, length)


@settings(max_examples=200)
@given(st.integers(0, 0x7FF), st.binary(min_size=1, max_size=64), st.data())
def test_seal_writes_the_reference_crc_and_returns_the_payload(cob_id, data, draw) -> None:
    offset = draw.draw(st.integers(0, len(data) - 1))
    buffer = bytearray(data)
    start = crc8_start(cob_id)
    sealed = NATIVE.seal(buffer, start, offset)
    expected = data[:offset] + bytes([crc8(start, data, offset)]) + data[offset + 1 :]
    assert type(sealed) is bytes
    assert sealed == expected == bytes(buffer)


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: NATIVE.crc8(0xFF, b"1234", 5), ValueError, "length 5 is outside the data's"),
        (lambda: NATIVE.crc8(0xFF, b"1234", -1), ValueError, "length -1 is outside"),
        (lambda: NATIVE.crc8(256, b"1234", 4), ValueError, "register must be 0..255, not 256"),
        (lambda: NATIVE.crc8(0xFF, "1234", 4), TypeError, "bytes-like object is required"),
        (lambda: NATIVE.crc8(0xFF, b"1234"), TypeError, "takes 3 arguments"),
        (lambda: NATIVE.seal(bytearray(4), 0xFF, 4), ValueError, "offset 4 is outside the 4-byte"),
        (lambda: NATIVE.seal(bytes(4), 0xFF, 3), TypeError, "buffer: bytearray"),
        (lambda: NATIVE.seal(bytearray(4), -1, 3), ValueError, "not -1"),
    ],
)
def test_bad_arguments_are_refused_with_a_message(call, error, message: str) -> None:
    with pytest.raises(error, match=message):
        call()


def test_the_module_is_cached_keyed_and_verified(tmp_path: Path) -> None:
    first = crc8_c.build(tmp_path)
    assert first.name.startswith("libcrc8_") and verified(first)
    built_ns = first.stat().st_mtime_ns
    assert crc8_c.build(tmp_path) == first and first.stat().st_mtime_ns == built_ns  # cached
    assert crc8_c.load(tmp_path).crc8(0xFF, b"123456789", 9) == 0x4B


def test_a_library_the_import_system_rejects_is_rebuilt(tmp_path: Path) -> None:
    """A zero-length library whose sidecar matches it passes the sha256 check, then the
    import system refuses it (ImportError): it is deleted and compiled again."""
    target = crc8_c.build(tmp_path)
    target.write_bytes(b"")
    target.with_name(target.name + ".sha256").write_text(hashlib.sha256(b"").hexdigest() + "\n")
    assert verified(target)
    module = crc8_c.load(tmp_path)
    assert module.crc8(0xFF, b"123456789", 9) == 0x4B
    assert target.stat().st_size > 0 and verified(target)


def test_a_truncated_library_is_not_loaded_but_rebuilt(tmp_path: Path) -> None:
    target = crc8_c.build(tmp_path)
    target.write_bytes(target.read_bytes()[:100])
    assert not verified(target) and not target.exists()
    assert crc8_c.build(tmp_path) == target and verified(target)
