"""The frames the cyclic exchange sends: python-can messages with an immutable payload.

python-can's ``virtual`` bus hands each receiver ``copy.deepcopy`` of every frame sent.
A plain ``can.Message`` deep copy runs ``Message.__init__`` again and deep-copies the
payload: measured with callgrind, 23k instructions of the 36k a virtual ``send`` costs, and
the virtual bus is most of a simulated cycle. A :class:`Frame` always holds its payload as
``bytes``, so its deep copy is a new message that shares the payload (an immutable object
is its own deep copy, as ``copy.deepcopy`` treats ``bytes``): 11k instructions. The sender
replaces ``data`` each cycle and never mutates it, so what a receiver got stays as it was.
Every other python-can interface reads a Frame as the ``can.Message`` it is.
"""

from __future__ import annotations

from typing import Any

import can


class Frame(can.Message):
    """A ``can.Message`` whose ``data`` is ``bytes`` (set ``data`` to bytes only)."""

    __slots__ = ()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.data = bytes(self.data)

    def __deepcopy__(self, memo: dict[int, Any] | None) -> Frame:
        data = self.data
        copy = Frame.__new__(Frame)
        copy.timestamp = self.timestamp
        copy.arbitration_id = self.arbitration_id
        copy.is_extended_id = self.is_extended_id
        copy.is_remote_frame = self.is_remote_frame
        copy.is_error_frame = self.is_error_frame
        copy.channel = self.channel
        copy.dlc = self.dlc
        copy.data = data if data.__class__ is bytes else bytearray(data)
        copy.is_fd = self.is_fd
        copy.is_rx = self.is_rx
        copy.bitrate_switch = self.bitrate_switch
        copy.error_state_indicator = self.error_state_indicator
        return copy
