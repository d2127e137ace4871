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
from hardware.canbus.transport import join_with_simple_inbox, open_bus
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


def test_a_bus_joins_its_channel_only_with_its_simple_inbox() -> None:
    """While a sender sends without pause, 40 buses open on its channel: every inbox the
    sender meets in the channel is a SimpleQueue (a bus joins with it, nothing is swapped in a
    list a sender walks), every bus receives every frame sent after it opened, in order, and
    no private channel is left behind. (The GIL makes the old in-place swap's window rare:
    this checks the design's property, it does not reproduce that race.)"""
    settings = _settings("transport-d-")
    sender = open_bus(settings)
    members: list[type] = []
    sent = [0]
    stop = threading.Event()

    def send() -> None:
        while not stop.is_set():
            members.extend(type(q) for q in virtual.channels[settings.channel])
            sender.send(_frame(0x80, sent[0].to_bytes(4, "little")))
            sent[0] += 1

    thread = threading.Thread(target=send)
    thread.start()
    opened = []
    try:
        for _ in range(40):
            bus = open_bus(settings)
            opened.append((bus, sent[0]))  # frames from this count on are owed to it
        time.sleep(0.05)
    finally:
        stop.set()
        thread.join()
    try:
        assert set(members) == {queue.SimpleQueue} and len(members) > 40
        assert not [c for c in virtual.channels if isinstance(c, tuple) and settings.channel in c]
        for bus, first_owed in opened:
            assert str(bus) == f"Virtual bus channel {settings.channel}"
            got = []
            while (message := bus.recv(0.0)) is not None:
                got.append(int.from_bytes(message.data, "little"))
            assert got == list(range(got[0], sent[0])) and got[0] <= first_owed
    finally:
        sender.shutdown()
        for bus, _ in opened:
            bus.shutdown()
    assert settings.channel not in virtual.channels


def test_a_bounded_inbox_is_not_swapped() -> None:
    bounded = can.Bus(interface="virtual", channel="transport-private", rx_queue_size=4)
    try:
        assert join_with_simple_inbox(bounded, "transport-f") is False
        assert type(bounded.queue) is queue.Queue and bounded.channel_id == "transport-private"
    finally:
        bounded.shutdown()


def test_udp_multicast_is_still_refused_by_name() -> None:
    settings = _settings("transport-e-")
    refused = type(settings)(**{**settings.__dict__, "interface": "udp_multicast"})
    with pytest.raises(ConfigError, match="udp_multicast"):
        open_bus(refused)
