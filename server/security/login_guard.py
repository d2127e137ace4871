"""Guards in front of Argon2: a token bucket per client address and a global slot limit.

A login costs an Argon2id verification (64 MiB, ~0.3 s of CPU) and, when it fails, a
durable write. The per-name throttle (:mod:`server.security.login_throttle`) does not stop
guesses spread over many names, so each client address gets a bucket of ``login_burst``
logins refilled at ``login_rate_per_s``, and at most ``password_checks_max`` verifications
run at once in one API process (others wait up to ``password_check_wait_s`` [s]).
The address is the TCP peer's; behind a proxy all clients share the proxy's bucket.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from server.errors import TooManyAttempts
from server.settings import Settings

# Buckets idle this long are full again and are dropped, bounding the table's size.
_IDLE_BUCKET_S = 3600.0
_PRUNE_ABOVE = 10_000


class LoginGuard:
    """Per-process login admission: :meth:`admit` per request, :meth:`password_slot` around
    the verification."""

    def __init__(self, settings: Settings) -> None:
        self._burst = float(settings.login_burst)
        self._rate_per_s = settings.login_rate_per_s
        self._wait_s = settings.password_check_wait_s
        self._slots = threading.BoundedSemaphore(settings.password_checks_max)
        self._lock = threading.Lock()
        self._buckets: dict[str, tuple[float, float]] = {}  # address -> (tokens, at [s])

    def admit(self, address: str) -> None:
        """Take one token of ``address``'s bucket; raise :class:`TooManyAttempts` if empty."""
        now = time.monotonic()
        with self._lock:
            tokens, at = self._buckets.get(address, (self._burst, now))
            tokens = min(self._burst, tokens + (now - at) * self._rate_per_s)
            if tokens < 1.0:
                self._buckets[address] = (tokens, now)
                raise TooManyAttempts(
                    (1.0 - tokens) / self._rate_per_s, "too many logins from your address"
                )
            self._buckets[address] = (tokens - 1.0, now)
            if len(self._buckets) > _PRUNE_ABOVE:
                self._prune(now)

    def _prune(self, now: float) -> None:
        for key in [k for k, (_, at) in self._buckets.items() if now - at > _IDLE_BUCKET_S]:
            del self._buckets[key]

    @contextmanager
    def password_slot(self) -> Iterator[None]:
        """Hold one of the verification slots; raise :class:`TooManyAttempts` after waiting
        ``password_check_wait_s`` [s] for one."""
        if not self._slots.acquire(timeout=self._wait_s):
            raise TooManyAttempts(1.0, "too many logins in progress")
        try:
            yield
        finally:
            self._slots.release()
