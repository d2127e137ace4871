"""The supervisor's lifecycle: one explicit state machine, every transition in one table.

::

    unconfigured --configure--> inactive --arm--> armed --start--> active
         active --complete--> holding          (the motion's last pose, held)
         active --stop--> stopping --standstill--> holding
         armed  --disarm--> inactive           holding --arm--> armed (a person re-arms)
         holding --release--> inactive         any state --fault--> fault
         fault --acknowledge--> inactive       (a person acknowledges; drives re-read)

Motion never restarts by itself: the only way into ``active`` is ``start`` from ``armed``,
and the only ways into ``armed`` are ``arm`` requests, each made by a person and each
running the pre-flight again. A stop is never refused: in ``active`` it starts the
controlled stop, in ``stopping`` it is already under way, anywhere else it changes nothing.
"""

from __future__ import annotations

from enum import StrEnum


class State(StrEnum):
    """The supervisor's states (ros2_control's lifecycle, with the stop states added)."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ARMED = "armed"
    ACTIVE = "active"
    STOPPING = "stopping"
    HOLDING = "holding"
    FAULT = "fault"


class Event(StrEnum):
    """What moves the machine: requests by a person, or what the loop observed."""

    CONFIGURE = "configure"
    ARM = "arm"
    DISARM = "disarm"
    START = "start"
    STOP = "stop"
    STANDSTILL = "standstill"
    COMPLETE = "complete"
    RELEASE = "release"
    FAULT = "fault"
    ACKNOWLEDGE = "acknowledge"


S, E = State, Event
TRANSITIONS: dict[tuple[State, Event], State] = {
    (S.UNCONFIGURED, E.CONFIGURE): S.INACTIVE,
    (S.INACTIVE, E.ARM): S.ARMED,
    (S.ARMED, E.DISARM): S.INACTIVE,
    (S.ARMED, E.START): S.ACTIVE,
    (S.ACTIVE, E.COMPLETE): S.HOLDING,
    (S.ACTIVE, E.STOP): S.STOPPING,
    (S.STOPPING, E.STANDSTILL): S.HOLDING,
    (S.HOLDING, E.ARM): S.ARMED,
    (S.HOLDING, E.RELEASE): S.INACTIVE,
    (S.FAULT, E.ACKNOWLEDGE): S.INACTIVE,
    **{(state, E.FAULT): S.FAULT for state in State},
    **{(state, E.STOP): state for state in State if state is not S.ACTIVE},
}


class IllegalTransition(Exception):
    """``event`` is not allowed in ``state``; the machine did not move."""

    def __init__(self, state: State, event: Event) -> None:
        self.state = state
        self.event = event
        allowed = sorted(e.value for (s, e) in TRANSITIONS if s is state)
        super().__init__(
            f"cannot {event.value} while {state.value} (allowed: {', '.join(allowed)})"
        )


class Lifecycle:
    """The current state and :meth:`fire`, which moves it or raises IllegalTransition."""

    def __init__(self, state: State = State.UNCONFIGURED) -> None:
        self.state = state

    def allows(self, event: Event) -> bool:
        """Whether ``event`` is allowed now."""
        return (self.state, event) in TRANSITIONS

    def fire(self, event: Event) -> State:
        """Apply ``event``; returns the new state."""
        try:
            self.state = TRANSITIONS[(self.state, event)]
        except KeyError:
            raise IllegalTransition(self.state, event) from None
        return self.state
