"""Logins this API process verified lately, so that a stop reaches the robot without the
database.

A stop (``POST /sessions/{id}/stop`` and ``/estop``) is never refused to a logged-in user,
but until stop 25 its login was read from the database like any request's: with the
database out of reach the stop answered 503 and never reached the supervisor (the motion
then stopped by itself once the console's heartbeat, refused alike, timed out), and with a
database slow to connect the stop waited for it. Every request whose login the database
confirmed leaves that login here (:meth:`RecentLogins.remember`, by the token's SHA-256);
a stop then uses it

- without reading the database when it was confirmed within ``STOP_FRESH_S`` [s]: during a
  motion the console's heartbeats confirm it four times a second, so a stop waits on no
  connection, lock or outage;
- when the database cannot answer (out of reach, or busy), if it was confirmed within the
  login's inactivity timeout; the stop is logged as such. Once a login lookup has found the
  database out of reach (``RecentLogins.database_lost``), a stop goes to this memory first
  until a lookup reaches it again, so a stop does not wait out a connect timeout each time.

The login rules (:func:`server.api.login.login_refusal`: revoked, deactivated, inactive)
are applied to the login as it was last read. A logout, a revocation, a deactivation or a
password change made through this process forgets the logins it ended
(:meth:`RecentLogins.forget`); one made through another API process reaches this one's
stop path up to ``STOP_FRESH_S`` late, or once the database is back: what such a login
could then do is stop the robot, which any logged-in user may do at any time. Only
the stop paths read from here; each API process has its own (at most ``CAPACITY`` logins,
the least recently confirmed dropped first).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable

from server.api.login import Login

STOP_FRESH_S = 2.0  # a login confirmed this recently [s] serves a stop without the database
CAPACITY = 1024  # logins kept per API process


class RecentLogins:
    """Logins by token digest, with the monotonic time [s] the database last confirmed each,
    and whether the database was out of reach at the last login lookup (``database_lost``)."""

    def __init__(self, capacity: int = CAPACITY, clock: Callable[[], float] = time.monotonic):
        self.capacity = capacity
        self._clock = clock
        self._logins: OrderedDict[str, tuple[Login, float]] = OrderedDict()
        self._lock = threading.Lock()
        # set by a login lookup the database could not answer, cleared by one it answered:
        # meanwhile a stop does not wait on the database first (a connect that times out)
        self.database_lost = False

    def remember(self, digest: str, login: Login) -> None:
        """``login`` as the database just confirmed it for the token of ``digest``."""
        with self._lock:
            self._logins[digest] = (login, self._clock())
            self._logins.move_to_end(digest)
            while len(self._logins) > self.capacity:
                self._logins.popitem(last=False)

    def confirmed_within(self, digest: str, age_s: float) -> tuple[Login, float] | None:
        """The login of ``digest`` and how long ago [s] it was confirmed, if within ``age_s``."""
        with self._lock:
            entry = self._logins.get(digest)
        if entry is None:
            return None
        login, confirmed_at = entry
        age = self._clock() - confirmed_at
        return (login, age) if age <= age_s else None

    def forget(self, user_id: int, login_id: int | None = None, keep: int | None = None) -> None:
        """Drop what this process remembers of a login (``login_id``: a logout) or of every
        login of a user but ``keep`` (revoked sessions, a deactivation, a password change),
        once the database has it: a stop no longer passes on it here, even while the
        database is away."""
        with self._lock:
            for digest, (login, _at) in list(self._logins.items()):
                if login.user.id != user_id or login.id == keep:
                    continue
                if login_id is None or login.id == login_id:
                    del self._logins[digest]
