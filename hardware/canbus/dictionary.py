"""The drive's object dictionary (``drive.eds``) and the object indices and COB-IDs we use.

The EDS is the one description of a drive; ``canopen`` parses it, with ``$NODEID`` resolved
per node. Node IDs are the Table I order plus one (``spine_actuator_1`` is node 1).
"""

from __future__ import annotations

from pathlib import Path

import canopen

EDS_PATH = Path(__file__).with_name("drive.eds")

NMT_COB_ID = 0x000
SYNC_COB_ID = 0x080
EMCY_BASE = 0x080
SDO_TX_BASE = 0x580
SDO_RX_BASE = 0x600
HEARTBEAT_BASE = 0x700

# CiA 301 communication objects
SYNC_PERIOD_US = 0x1006
PRODUCER_HEARTBEAT_MS = 0x1017
SYNC_COUNTER_OVERFLOW = 0x1019
RPDO_COMMUNICATION = 0x1400
RPDO_MAPPING = 0x1600
TPDO_COMMUNICATION = 0x1800
TPDO_MAPPING = 0x1A00

# our drive profile (manufacturer objects)
INTEGRITY_SETTINGS = 0x2000  # sub 1 enabled (0/1), sub 2 max counter delta
RECEIVE_INTEGRITY = 0x2001  # sub 1 counter, sub 2 CRC-8 of the RPDOs
TRANSMIT_INTEGRITY = 0x2002  # sub 1 counter, sub 2 CRC-8 of the TPDOs
RPDO_TIMEOUT_MS = 0x2003  # the connection loss time of 0x6007
COUNTER_SUBINDEX = 1
CRC_SUBINDEX = 2

# CiA 402
ABORT_CONNECTION_OPTION = 0x6007
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION = 0x605A
MODES_OF_OPERATION = 0x6060
MODES_OF_OPERATION_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
FOLLOWING_ERROR_WINDOW = 0x6065
VELOCITY_ACTUAL = 0x606C
MAX_TORQUE = 0x6072
RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
TARGET_POSITION = 0x607A
QUICK_STOP_DECELERATION = 0x6085
TORQUE_OFFSET = 0x60B2
INTERPOLATION_PERIOD = 0x60C2  # sub 1 value, sub 2 index: period = value * 10**index s
SUPPORTED_DRIVE_MODES = 0x6502

CSP_MODE = 8  # 0x6060: cyclic synchronous position
ABORT_QUICK_STOP = 3  # 0x6007: quick stop on connection loss


def load_dictionary(node_id: int) -> canopen.ObjectDictionary:
    """The drive's object dictionary for ``node_id`` (1..127), parsed from ``drive.eds``."""
    return canopen.import_od(str(EDS_PATH), node_id)


def interpolation_period(period_s: float) -> tuple[int, int]:
    """0x60C2 (value, index) for a period in [s]: value * 10**index, value in 1..255."""
    for index in range(0, -7, -1):
        value = period_s / 10.0**index
        if round(value) <= 255 and abs(value - round(value)) < 1e-9 * max(value, 1.0):
            return round(value), index
    raise ValueError(f"{period_s} s is not expressible as value * 10**index with value <= 255")
