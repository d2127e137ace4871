"""Frames: the deep copy python-can's virtual bus makes of a Frame is a full, independent
copy, equal in every field to the one of a plain can.Message, and arrives as sent."""

from __future__ import annotations

import copy
import time

import can

from hardware.canbus.frame import Frame

FIELDS = (
    "timestamp",
    "arbitration_id",
    "is_extended_id",
    "is_remote_frame",
    "is_error_frame",
    "channel",
    "dlc",
    "data",
    "is_fd",
    "is_rx",
    "bitrate_switch",
    "error_state_indicator",
)


def _frame() -> Frame:
    return Frame(
        timestamp=12.5,
        arbitration_id=0x185,
        is_extended_id=False,
        data=bytes(range(16)),
        is_fd=True,
        bitrate_switch=True,
        channel="exo-spine_a",
    )


def test_a_frame_holds_bytes_and_its_copy_equals_a_message_copy() -> None:
    frame = _frame()
    assert type(frame.data) is bytes
    ours = copy.deepcopy(frame)
    plain = copy.deepcopy(can.Message(**{f: getattr(frame, f) for f in FIELDS}))
    assert ours is not frame and isinstance(ours, can.Message)
    for field in FIELDS:
        assert getattr(ours, field) == getattr(frame, field) == getattr(plain, field), field
    assert ours.equals(plain)


def test_the_copy_stays_as_it_was_when_the_sender_goes_on() -> None:
    frame = _frame()
    received = copy.deepcopy(frame)
    frame.data = bytes(16)  # the next cycle's payload
    frame.timestamp = 13.0
    assert received.data == bytes(range(16)) and received.timestamp == 12.5


def test_a_mutable_payload_is_copied_not_shared() -> None:
    frame = _frame()
    frame.data = bytearray(b"\x01\x02")  # not how we send, but a deep copy all the same
    received = copy.deepcopy(frame)
    frame.data[0] = 0xFF
    assert received.data == bytearray(b"\x01\x02") and received.data is not frame.data


def test_a_frame_crosses_the_virtual_bus_unchanged() -> None:
    channel = f"frame-{time.monotonic_ns()}"
    sender = can.Bus(interface="virtual", channel=channel, protocol=can.CanProtocol.CAN_FD)
    receiver = can.Bus(interface="virtual", channel=channel, protocol=can.CanProtocol.CAN_FD)
    try:
        frame = _frame()
        sender.send(frame)
        frame.data = bytes(16)
        sender.send(frame)
        first, second = receiver.recv(1.0), receiver.recv(1.0)
        assert first.data == bytes(range(16)) and second.data == bytes(16)
        assert (first.arbitration_id, first.is_fd, first.bitrate_switch) == (0x185, True, True)
        assert first.is_rx and first.channel == channel and receiver.recv(0.0) is None
    finally:
        sender.shutdown()
        receiver.shutdown()
