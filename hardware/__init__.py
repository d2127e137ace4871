"""Hardware side of the stack: the CAN layer (``hardware.canbus``), the simulated robot on
the bus (``hardware.sim``), the real-time pacing loop and the ``exo can`` command line.

Imports run one way: server -> hardware -> solver. docs/can-protocol.md describes the wire.
"""
