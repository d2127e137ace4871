"""python-can buses from the settings: the interface is configuration, not code.

``virtual`` (in-process, one channel per bus) for tests and the demo; ``socketcan``,
``pcan``, ``kvaser`` and the other python-can interfaces for hardware, with interface
specific arguments in the bus's ``options``. ``udp_multicast`` is refused by name.

A ``virtual`` bus gets a :class:`queue.SimpleQueue` inbox (:func:`join_with_simple_inbox`):
python-can hands every frame sent on a channel to the inbox queue of each other bus object on
it, a ``queue.Queue`` whose put and get take a Python-level lock and condition each (about 4
us a frame here, against 0.2 us for the C-implemented SimpleQueue), and a simulated cycle at
1 kHz moves about 47 frames each way (docs/can-protocol.md, "The virtual bus's inboxes").
"""

from __future__ import annotations

import itertools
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
    if bus.interface != "virtual":
        return can.Bus(interface=bus.interface, channel=bus.channel, **kwargs)
    # opened on a channel of its own, nobody sends to it while its inbox is swapped
    opened = can.Bus(interface="virtual", channel=(_OPENING, bus.channel, next(_opened)), **kwargs)
    if not join_with_simple_inbox(opened, bus.channel):  # not python-can 4.x's layout
        opened.shutdown()
        opened = can.Bus(interface="virtual", channel=bus.channel, **kwargs)
    return opened


_OPENING = "opening"  # the private channels' tag
_opened = itertools.count()


def join_with_simple_inbox(bus: virtual.VirtualBus, channel_id: object) -> bool:
    """Give ``bus``, opened on a private channel, an unbounded ``queue.SimpleQueue`` inbox
    and move it onto the channel ``channel_id``; False (nothing changed) if the bus is not
    laid out as python-can 4.x's (``queue``, ``channel``, ``channel_id``), or was opened
    with a bounded ``rx_queue_size`` (a SimpleQueue has no bound).

    What the virtual bus does with an inbox is ``put(frame, block=True, timeout=...)`` from
    the senders, ``get(block=True, timeout=...)`` in its receive (raising ``queue.Empty``)
    and removal from its channel's list on shutdown, all of which a SimpleQueue does alike.
    A sender walks the channel's list without python-can's channel lock, so an inbox swapped
    in place could take a frame into the queue it replaced; the bus therefore joins the
    channel only once its inbox is the SimpleQueue, under the lock.
    """
    inbox = getattr(bus, "queue", None)
    private = getattr(bus, "channel", None)
    if type(inbox) is not queue.Queue or inbox.maxsize or not isinstance(private, list):
        return False
    if not hasattr(bus, "channel_id"):
        return False
    with virtual.channels_lock:
        private.remove(inbox)
        if not private:
            virtual.channels.pop(bus.channel_id, None)
        bus.queue = queue.SimpleQueue()
        bus.channel_id = channel_id
        bus.channel = virtual.channels.setdefault(channel_id, [])
        bus.channel.append(bus.queue)
        bus.channel_info = f"Virtual bus channel {channel_id}"
    return True
