"""Transport: a virtual bus opened by ``open_bus`` gets a SimpleQueue inbox and still behaves
as python-can's virtual bus: frames both ways, with plain VirtualBus objects on the same
channel too, blocking receive with a timeout, shutdown leaving the channel."""

from __future__ import annotations

import queue
import threading
import time

import can
import pytest
from can.interfaces import virtual

from hardware.canbus.frame import Frame
from hardware.canbus.settings import CanSettings
from hardware.canbus.transport import open_bus, simple_inbox
from hardware.errors import ConfigError


def _settings(prefix: str):
    return CanSettings.default().with_channel_prefix(prefix).buses[0]


def _frame(cob_id: int, payload: bytes) -> Frame:
    return Frame(arbitration_id=cob_id, is_extended_id=False, data=payload, is_fd=True)


def test_open_virtual_buses_have_simple_inboxes_and_exchange_frames() -> None:
    settings = _settings("transport-a-")
    master, robot = open_bus(settings), open_bus(settings)
    try:
        for bus in (master, robot):
            assert type(bus.queue) is queue.SimpleQueue
            assert any(member is bus.queue for member in virtual.channels[settings.channel])
        master.send(_frame(0x80, bytes([7])))
        robot.send(_frame(0x181, bytes(range(12))))
        got = robot.recv(0.0)
        assert got is not None and got.arbitration_id == 0x80 and bytes(got.data) == b"\x07"
        back = master.recv(0.0)
        assert back is not None and bytes(back.data) == bytes(range(12)) and back.is_rx
        assert master.recv(0.0) is None and robot.recv(0.0) is None  # nothing echoed
    finally:
        master.shutdown()
        robot.shutdown()
    assert settings.channel not in virtual.channels  # both inboxes left the channel


def test_a_plain_virtual_bus_on_the_channel_talks_with_ours() -> None:
    settings = _settings("transport-b-")
    ours = open_bus(settings)
    plain = can.Bus(interface="virtual", channel=settings.channel, receive_own_messages=False)
    try:
        assert type(plain.queue) is queue.Queue
        plain.send(can.Message(arbitration_id=0x201, is_extended_id=False, data=[1, 2]))
        ours.send(_frame(0x181, bytes([3])))
        assert bytes(ours.recv(0.0).data) == b"\x01\x02"
        assert bytes(plain.recv(0.0).data) == b"\x03"
    finally:
        ours.shutdown()
        plain.shutdown()


def test_a_blocking_receive_waits_for_its_timeout_or_a_frame() -> None:
    settings = _settings("transport-c-")
    master, robot = open_bus(settings), open_bus(settings)
    try:
        start = time.monotonic()
        assert robot.recv(0.05) is None
        waited_s = time.monotonic() - start
        assert 0.04 <= waited_s < 1.0
        timer = threading.Timer(0.05, master.send, args=(_frame(0x80, b"\x01"),))
        timer.start()
        got = robot.recv(2.0)
        timer.join()
        assert got is not None and got.arbitration_id == 0x80
    finally:
        master.shutdown()
        robot.shutdown()


def test_a_bounded_inbox_is_kept_and_a_used_one_is_not_swapped() -> None:
    channel = "transport-d"
    bounded = can.Bus(interface="virtual", channel=channel, rx_queue_size=4)
    used = can.Bus(interface="virtual", channel=channel)
    try:
        assert simple_inbox(bounded) is False and type(bounded.queue) is queue.Queue
        bounded.send(can.Message(arbitration_id=0x80, is_extended_id=False, data=[]))
        assert simple_inbox(used) is False  # a frame is waiting in it
        assert used.recv(0.0) is not None
        assert simple_inbox(used) is True and type(used.queue) is queue.SimpleQueue
    finally:
        bounded.shutdown()
        used.shutdown()


def test_udp_multicast_is_still_refused_by_name() -> None:
    settings = _settings("transport-e-")
    refused = type(settings)(**{**settings.__dict__, "interface": "udp_multicast"})
    with pytest.raises(ConfigError, match="udp_multicast"):
        open_bus(refused)
