"""python-can buses from the settings: the interface is configuration, not code.

``virtual`` (in-process, one channel per bus) for tests and the demo; ``socketcan``,
``pcan``, ``kvaser`` and the other python-can interfaces for hardware, with interface
specific arguments in the bus's ``options``. ``udp_multicast`` is refused by name.

A ``virtual`` bus gets a :class:`queue.SimpleQueue` inbox (:func:`simple_inbox`): python-can
hands every frame sent on a channel to the inbox queue of each other bus object on it, a
``queue.Queue`` whose put and get take a Python-level lock and condition each (about 4 us a
frame here, against 0.2 us for the C-implemented SimpleQueue), and a simulated cycle at 1 kHz
moves about 47 frames each way (docs/can-protocol.md, "Cost per cycle").
"""

from __future__ import annotations

import queue

import can
from can.interfaces import virtual

from hardware.canbus.settings import REFUSED_INTERFACES, BusSettings
from hardware.errors import ConfigError

# SocketCAN error frames (linux/can/error.h), as python-can delivers them (is_error_frame):
# the error class in the arbitration ID, the controller status in data[1].
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_CRTL_RX_PASSIVE = 0x10
CAN_ERR_CRTL_TX_PASSIVE = 0x20


def open_bus(bus: BusSettings) -> can.BusABC:
    """Open one python-can bus object for ``bus`` (the caller shuts it down)."""
    if bus.interface in REFUSED_INTERFACES:
        raise ConfigError(
            f"bus {bus.name}.interface",
            f"{bus.interface!r} is refused: {REFUSED_INTERFACES[bus.interface]}",
        )
    kwargs = {"bitrate": bus.nominal_bitrate, "receive_own_messages": False, **bus.options}
    if bus.protocol == "fd":
        kwargs.update(fd=True, data_bitrate=bus.data_bitrate)
        if bus.interface == "virtual":
            kwargs["protocol"] = can.CanProtocol.CAN_FD
    opened = can.Bus(interface=bus.interface, channel=bus.channel, **kwargs)
    if isinstance(opened, virtual.VirtualBus):
        simple_inbox(opened)
    return opened


def simple_inbox(bus: virtual.VirtualBus) -> bool:
    """Replace ``bus``'s inbox, in its channel too, by an unbounded ``queue.SimpleQueue``.

    What python-can's VirtualBus does with its inbox is ``put(frame, block=True,
    timeout=...)`` from the senders, ``get(block=True, timeout=...)`` in its receive (raising
    ``queue.Empty``) and removal from the channel list on shutdown, all of which a SimpleQueue
    does alike. The swap is made under the channel lock before any frame can arrive (the bus
    was opened just now) and only if the bus is laid out as that (python-can 4.x: ``queue``,
    ``channel``); it returns whether it was made. A bus opened with a bounded
    ``rx_queue_size`` keeps its Queue (a SimpleQueue has no bound).
    """
    inbox = getattr(bus, "queue", None)
    channel = getattr(bus, "channel", None)
    if type(inbox) is not queue.Queue or not isinstance(channel, list) or inbox.maxsize:
        return False
    with virtual.channels_lock:
        for i, member in enumerate(channel):
            if member is inbox and inbox.empty():
                bus.queue = channel[i] = queue.SimpleQueue()
                return True
    return False
