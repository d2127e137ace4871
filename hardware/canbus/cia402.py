"""The CiA 402 power state machine: controlword commands, statusword states, transitions.

The master drives it through ``canopen.BaseNode402`` (SDO, at bring-up) or through the
controlword of the cyclic command frame; the simulated drives implement
:func:`next_state`, transition by transition as numbered in CiA 402 (IEC 61800-7-201).
"""

from __future__ import annotations

NOT_READY = "NOT READY TO SWITCH ON"
SWITCH_ON_DISABLED = "SWITCH ON DISABLED"
READY_TO_SWITCH_ON = "READY TO SWITCH ON"
SWITCHED_ON = "SWITCHED ON"
OPERATION_ENABLED = "OPERATION ENABLED"
QUICK_STOP_ACTIVE = "QUICK STOP ACTIVE"
FAULT_REACTION_ACTIVE = "FAULT REACTION ACTIVE"
FAULT = "FAULT"

# controlword commands (the bits the state machine reads: 0..3 and 7)
CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE_OPERATION = 0x000F
CW_DISABLE_VOLTAGE = 0x0000
CW_QUICK_STOP = 0x0002
CW_FAULT_RESET = 0x0080
# from any state (FAULT included) to OPERATION ENABLED, one controlword after the other, each
# held until the drive has taken it: disable, fault reset, shutdown, switch on, enable
RECOVERY_CONTROLWORDS = (
    CW_DISABLE_VOLTAGE,
    CW_FAULT_RESET,
    CW_SHUTDOWN,
    CW_SWITCH_ON,
    CW_ENABLE_OPERATION,
)

# statusword: state bits (masked) and the profile bits we use
STATE_BITS: dict[str, tuple[int, int]] = {
    NOT_READY: (0x4F, 0x00),
    SWITCH_ON_DISABLED: (0x4F, 0x40),
    READY_TO_SWITCH_ON: (0x6F, 0x21),
    SWITCHED_ON: (0x6F, 0x23),
    OPERATION_ENABLED: (0x6F, 0x27),
    QUICK_STOP_ACTIVE: (0x6F, 0x07),
    FAULT_REACTION_ACTIVE: (0x4F, 0x0F),
    FAULT: (0x4F, 0x08),
}
SW_VOLTAGE_ENABLED = 1 << 4
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_TARGET_REACHED = 1 << 10
SW_INTERNAL_LIMIT = 1 << 11
SW_FOLLOWS_TARGET = 1 << 12  # CSP: the drive follows the target position
SW_FOLLOWING_ERROR = 1 << 13

OPERATION_ENABLED_MASK, OPERATION_ENABLED_VALUE = STATE_BITS[OPERATION_ENABLED]


def state_of(statusword: int) -> str:
    """The state a statusword reports (the CiA 402 masks, most specific first)."""
    for state, (mask, value) in STATE_BITS.items():
        if statusword & mask == value:
            return state
    return "UNKNOWN"


def _state_statusword(state: str) -> int:
    value = STATE_BITS[state][1]
    if state in (READY_TO_SWITCH_ON, SWITCHED_ON, OPERATION_ENABLED, QUICK_STOP_ACTIVE):
        value |= SW_VOLTAGE_ENABLED
    return value


_STATE_STATUSWORDS = {state: _state_statusword(state) for state in STATE_BITS}


def statusword_of(state: str) -> int:
    """The state bits of ``state``, with 'voltage enabled' set where power is on."""
    return _STATE_STATUSWORDS[state]


def expected_state(controlword: int) -> str:
    """The steady state a master's controlword asks for (what the receiver checks)."""
    if controlword & 0x8F == CW_ENABLE_OPERATION:
        return OPERATION_ENABLED
    if controlword & 0x86 == CW_QUICK_STOP:
        return QUICK_STOP_ACTIVE
    if controlword & 0x8F == CW_SWITCH_ON:
        return SWITCHED_ON
    if controlword & 0x87 == CW_SHUTDOWN:
        return READY_TO_SWITCH_ON
    return SWITCH_ON_DISABLED


def next_state(state: str, controlword: int, previous_controlword: int) -> str:
    """Drive-side transition for a controlword write (CiA 402 transitions 2..16).

    Fault reset (15) is the rising edge of bit 7; 'fault' entries (13, 14) are the drive's
    own and not reachable by a controlword. Quick stop option 0x605A = 6 is assumed: after
    a quick stop the drive stays in QUICK STOP ACTIVE, holding, until enabled again (16) or
    disabled (12).
    """
    if state == FAULT:
        rising_reset = controlword & 0x80 and not previous_controlword & 0x80
        return SWITCH_ON_DISABLED if rising_reset else FAULT  # 15
    if state in (NOT_READY, FAULT_REACTION_ACTIVE):
        return state
    disable_voltage = controlword & 0x82 == 0x00
    quick_stop = controlword & 0x86 == 0x02
    shutdown = controlword & 0x87 == 0x06
    switch_on = controlword & 0x8F == 0x07
    enable = controlword & 0x8F == 0x0F
    if state == SWITCH_ON_DISABLED:
        return READY_TO_SWITCH_ON if shutdown else state  # 2
    if state == READY_TO_SWITCH_ON:
        if disable_voltage or quick_stop:
            return SWITCH_ON_DISABLED  # 7
        if switch_on:
            return SWITCHED_ON  # 3
        return OPERATION_ENABLED if enable else state  # 3 + 4
    if state == SWITCHED_ON:
        if disable_voltage or quick_stop:
            return SWITCH_ON_DISABLED  # 10
        if shutdown:
            return READY_TO_SWITCH_ON  # 6
        return OPERATION_ENABLED if enable else state  # 4
    if state == OPERATION_ENABLED:
        if disable_voltage:
            return SWITCH_ON_DISABLED  # 9
        if quick_stop:
            return QUICK_STOP_ACTIVE  # 11
        if shutdown:
            return READY_TO_SWITCH_ON  # 8
        return SWITCHED_ON if switch_on else state  # 5
    if state == QUICK_STOP_ACTIVE:
        if disable_voltage:
            return SWITCH_ON_DISABLED  # 12
        return OPERATION_ENABLED if enable else state  # 16
    raise ValueError(f"unknown CiA 402 state {state!r}")
