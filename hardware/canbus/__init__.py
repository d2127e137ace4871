"""The CAN layer: CiA 402 drives in cyclic synchronous position mode on one or more buses.

- ``drive.eds`` / :mod:`dictionary`: the drive's object dictionary, parsed by ``canopen``.
- :mod:`pdo_layout` and :mod:`codec`: the cyclic PDOs, read from that dictionary and
  encoded with precompiled ``struct`` codecs; :mod:`integrity`: counter and CRC-8 (the
  reference; :mod:`crc8_c` runs it in C, ``crc8.c``).
- :mod:`settings`, :mod:`bus_load`, :mod:`transport`: the bus layout, its budget, python-can.
- :mod:`bring_up` (:class:`CanMaster`) and :mod:`cyclic` (:class:`CyclicExchange`): the
  master side the supervisor calls; :mod:`heartbeat`: consumer supervision;
  :mod:`recorder`: BLF recording of the raw traffic (written by :mod:`blf_writer` in a
  process of its own).

docs/can-protocol.md is the narrative; this package is the one source of truth.
"""
