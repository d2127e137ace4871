"""Integrity of the cyclic PDOs: a sequence counter and a CRC-8, as the E2E profiles do.

Every cyclic PDO of our drive profile ends in two bytes: a counter (UINT8, +1 per frame a
sender sends on that COB-ID, wrapping at 256) and a CRC-8/SAE-J1850 (polynomial 0x1D, init
0xFF, final XOR 0xFF, as AUTOSAR E2E profile 1) over the data ID (the COB-ID, two bytes
little endian) followed by every byte before the CRC. The data ID makes a frame sent under
another drive's COB-ID fail the check (masquerade); the counter shows loss, repetition and
reordering. A receiver accepts an advance of 1..max_delta.
"""

from __future__ import annotations

POLYNOMIAL = 0x1D
INIT = 0xFF
FINAL_XOR = 0xFF


def _table() -> bytes:
    table = bytearray(256)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ POLYNOMIAL) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[byte] = crc
    return bytes(table)


CRC8_TABLE = _table()


def crc8_start(cob_id: int) -> int:
    """CRC register after the data ID of ``cob_id`` (precomputed once per PDO)."""
    crc = INIT
    for byte in (cob_id & 0xFF, cob_id >> 8):
        crc = CRC8_TABLE[crc ^ byte]
    return crc


def crc8(start: int, data: bytes | bytearray | memoryview, length: int) -> int:
    """CRC-8/SAE-J1850 of ``data[:length]`` continued from the register ``start``."""
    table = CRC8_TABLE
    crc = start
    for byte in data[:length]:
        crc = table[crc ^ byte]
    return crc ^ FINAL_XOR


def counter_advance(previous: int, received: int) -> int:
    """How far a UINT8 counter advanced, 0..255 (0: repeated; 255: went back one)."""
    return (received - previous) & 0xFF
