"""python-can buses from the settings: the interface is configuration, not code.

``virtual`` (in-process, one channel per bus) for tests and the demo; ``socketcan``,
``pcan``, ``kvaser`` and the other python-can interfaces for hardware, with interface
specific arguments in the bus's ``options``. ``udp_multicast`` is refused by name.
"""

from __future__ import annotations

import can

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
    return can.Bus(interface=bus.interface, channel=bus.channel, **kwargs)
