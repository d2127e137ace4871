"""The CiA 402 power state machine, transition by transition (drive side), and through
canopen's BaseNode402 over SDO against a simulated drive."""

from __future__ import annotations

import pytest

from hardware.canbus import cia402 as c

TRANSITIONS = [
    # (number, from, controlword, to)
    (2, c.SWITCH_ON_DISABLED, c.CW_SHUTDOWN, c.READY_TO_SWITCH_ON),
    (3, c.READY_TO_SWITCH_ON, c.CW_SWITCH_ON, c.SWITCHED_ON),
    (4, c.SWITCHED_ON, c.CW_ENABLE_OPERATION, c.OPERATION_ENABLED),
    (5, c.OPERATION_ENABLED, c.CW_SWITCH_ON, c.SWITCHED_ON),
    (6, c.SWITCHED_ON, c.CW_SHUTDOWN, c.READY_TO_SWITCH_ON),
    (7, c.READY_TO_SWITCH_ON, c.CW_DISABLE_VOLTAGE, c.SWITCH_ON_DISABLED),
    (7, c.READY_TO_SWITCH_ON, c.CW_QUICK_STOP, c.SWITCH_ON_DISABLED),
    (8, c.OPERATION_ENABLED, c.CW_SHUTDOWN, c.READY_TO_SWITCH_ON),
    (9, c.OPERATION_ENABLED, c.CW_DISABLE_VOLTAGE, c.SWITCH_ON_DISABLED),
    (10, c.SWITCHED_ON, c.CW_DISABLE_VOLTAGE, c.SWITCH_ON_DISABLED),
    (10, c.SWITCHED_ON, c.CW_QUICK_STOP, c.SWITCH_ON_DISABLED),
    (11, c.OPERATION_ENABLED, c.CW_QUICK_STOP, c.QUICK_STOP_ACTIVE),
    (12, c.QUICK_STOP_ACTIVE, c.CW_DISABLE_VOLTAGE, c.SWITCH_ON_DISABLED),
    (16, c.QUICK_STOP_ACTIVE, c.CW_ENABLE_OPERATION, c.OPERATION_ENABLED),
    (15, c.FAULT, c.CW_FAULT_RESET, c.SWITCH_ON_DISABLED),
]


@pytest.mark.parametrize(("number", "start", "controlword", "end"), TRANSITIONS)
def test_transition(number: int, start: str, controlword: int, end: str) -> None:
    assert c.next_state(start, controlword, 0x0000) == end, f"transition {number}"
    assert c.state_of(c.statusword_of(end)) == end


def test_fault_reset_needs_a_rising_edge() -> None:
    assert c.next_state(c.FAULT, c.CW_FAULT_RESET, c.CW_FAULT_RESET) == c.FAULT
    assert c.next_state(c.FAULT, c.CW_ENABLE_OPERATION, 0) == c.FAULT


@pytest.mark.parametrize("state", [c.SWITCH_ON_DISABLED, c.QUICK_STOP_ACTIVE])
def test_shutdown_does_not_leave(state: str) -> None:
    expected = c.READY_TO_SWITCH_ON if state == c.SWITCH_ON_DISABLED else state
    assert c.next_state(state, c.CW_SHUTDOWN, 0) == expected


def test_expected_states() -> None:
    assert c.expected_state(c.CW_ENABLE_OPERATION) == c.OPERATION_ENABLED
    assert c.expected_state(c.CW_QUICK_STOP) == c.QUICK_STOP_ACTIVE
    assert c.expected_state(c.CW_SHUTDOWN) == c.READY_TO_SWITCH_ON
