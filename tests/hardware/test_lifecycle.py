"""The supervisor's lifecycle, state by state."""

from __future__ import annotations

import pytest

from hardware.supervisor.faults import REACTIONS, FaultClass
from hardware.supervisor.lifecycle import TRANSITIONS, Event, IllegalTransition, Lifecycle, State

EXPECTED = {
    State.UNCONFIGURED: {
        Event.CONFIGURE: State.INACTIVE,
        Event.STOP: State.UNCONFIGURED,
        Event.FAULT: State.FAULT,
    },
    State.INACTIVE: {Event.ARM: State.ARMED, Event.STOP: State.INACTIVE, Event.FAULT: State.FAULT},
    State.ARMED: {
        Event.DISARM: State.INACTIVE,
        Event.START: State.ACTIVE,
        Event.STOP: State.ARMED,
        Event.FAULT: State.FAULT,
    },
    State.ACTIVE: {
        Event.COMPLETE: State.HOLDING,
        Event.STOP: State.STOPPING,
        Event.FAULT: State.FAULT,
    },
    State.STOPPING: {
        Event.STOP: State.STOPPING,
        Event.STANDSTILL: State.HOLDING,
        Event.FAULT: State.FAULT,
    },
    State.HOLDING: {
        Event.STOP: State.HOLDING,
        Event.ARM: State.ARMED,
        Event.RELEASE: State.INACTIVE,
        Event.FAULT: State.FAULT,
    },
    State.FAULT: {
        Event.ACKNOWLEDGE: State.INACTIVE,
        Event.STOP: State.FAULT,
        Event.FAULT: State.FAULT,
    },
}


@pytest.mark.parametrize("state", list(State))
@pytest.mark.parametrize("event", list(Event))
def test_every_state_and_event(state: State, event: Event) -> None:
    machine = Lifecycle(state)
    expected = EXPECTED[state].get(event)
    if expected is None:
        with pytest.raises(IllegalTransition, match=f"cannot {event.value} while {state.value}"):
            machine.fire(event)
        assert machine.state is state
        assert not machine.allows(event)
    else:
        assert machine.fire(event) is expected
        assert machine.state is expected


def test_the_table_is_exactly_the_documented_one() -> None:
    assert {(s, e): t for s, row in EXPECTED.items() for e, t in row.items()} == TRANSITIONS


def test_motion_restarts_only_from_armed_and_armed_only_by_arm() -> None:
    into_active = {(s, e) for (s, e), t in TRANSITIONS.items() if t is State.ACTIVE}
    into_armed = {(s, e) for (s, e), t in TRANSITIONS.items() if t is State.ARMED and s != t}
    assert into_active == {(State.ARMED, Event.START)}
    assert {e for _, e in into_armed} == {Event.ARM}


def test_a_stop_is_refused_in_no_state() -> None:
    for state in State:
        assert Lifecycle(state).allows(Event.STOP)


def test_every_fault_class_has_a_stop_category_and_category_0_is_the_exception() -> None:
    assert set(REACTIONS) == set(FaultClass)
    assert {c for c, r in REACTIONS.items() if r.category == 0} == {FaultClass.DRIVE_FAULT}
    assert all(r.category == 2 and r.ramp_s > 0 for c, r in REACTIONS.items() if r.category)
    assert not REACTIONS[FaultClass.OPERATOR_STOP].is_fault
