"""The simulated robot on the bus: 20 CiA 402 drives with servo plants and fault injection.

It touches the master only through CAN frames on python-can buses (one bus object per
bus, shared by the drives on it), and runs when it is given a turn: ``SimulatedRobot.poll``
from the master's loop, in the same thread (or ``serving()`` in a helper thread during
bring-up, when the master blocks on SDO answers).
"""
