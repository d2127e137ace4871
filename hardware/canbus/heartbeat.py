"""Heartbeat consumer: the supervision canopen lacks (CiA 301 0x1016 semantics).

Each drive must be heard within the consumer time; a silent drive is reported once per
episode (the report repeats only after a heartbeat was heard again), and a heartbeat that
announces a state other than OPERATIONAL is reported each time it arrives.
"""

from __future__ import annotations

from collections.abc import Sequence

from hardware.errors import HeartbeatTimeout, LinkFault, NmtStateChanged

NMT_OPERATIONAL = 0x05


class HeartbeatMonitor:
    """Consumer of the heartbeats of ``names`` (node IDs ``node_ids``), timeout in [s]."""

    def __init__(
        self, names: Sequence[str], node_ids: Sequence[int], timeout_s: float, now_s: float
    ) -> None:
        self.timeout_s = timeout_s
        self._name = dict(zip(node_ids, names, strict=True))
        self._index = {node: i for i, node in enumerate(node_ids)}
        self._nodes = list(node_ids)
        self.last_s = [now_s] * len(names)
        self.state = [NMT_OPERATIONAL] * len(names)
        self._reported = [False] * len(names)

    def feed(self, node_id: int, state: int, now_s: float, faults: list[LinkFault]) -> None:
        """A heartbeat of ``node_id`` announcing NMT ``state`` arrived at ``now_s``."""
        i = self._index.get(node_id)
        if i is None:
            return
        self.last_s[i] = now_s
        self._reported[i] = False
        self.state[i] = state
        if state != NMT_OPERATIONAL:
            faults.append(NmtStateChanged(self._name[node_id], state))

    def check(self, now_s: float, faults: list[LinkFault]) -> None:
        """Append a :class:`HeartbeatTimeout` for each drive silent longer than the timeout."""
        limit = now_s - self.timeout_s
        if not self.last_s or min(self.last_s) >= limit:
            return  # nobody silent (the common case, without a loop)
        for i, last in enumerate(self.last_s):
            if last < limit and not self._reported[i]:
                self._reported[i] = True
                name = self._name[self._nodes[i]]
                faults.append(HeartbeatTimeout(name, now_s - last, self.timeout_s))
