"""A bounded, thread-safe memo: what a process computed once and may be asked again.

The API checks motions in its threads and a worker solves one job after another, so the
same model-derived values (a wearer's harness attachments, a walk's reference postures, a
trajectory's actuator series) are asked for many times. A :class:`Memo` keeps the last
``size`` keys' values and drops the least recently used; two threads computing the same
missing key both compute it (the work is pure) and the later one's value is kept.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

Key = TypeVar("Key", bound=Hashable)
Value = TypeVar("Value")


class Memo(Generic[Key, Value]):
    """The values of the last ``size`` keys asked for (least recently used dropped first)."""

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f"a memo holds at least one value, not {size}")
        self.size = size
        self._values: OrderedDict[Key, Value] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)

    def __contains__(self, key: object) -> bool:
        """Whether ``key``'s value is kept (its place in the order is left as it is)."""
        with self._lock:
            return key in self._values

    def get(self, key: Key, compute: Callable[[], Value]) -> Value:
        """The value kept for ``key``, else ``compute()``, kept (an exception is not)."""
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key]
        value = compute()  # outside the lock: other keys are served meanwhile
        with self._lock:
            self._values[key] = value
            self._values.move_to_end(key)
            while len(self._values) > self.size:
                self._values.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every value."""
        with self._lock:
            self._values.clear()
