"""The simulated buses' periodic messages (the drives' heartbeats), serviced on the poll."""

from __future__ import annotations

from hardware.sim.polled_network import PolledNetwork


def test_tasks_are_due_on_their_period_and_stop_when_stopped() -> None:
    network = PolledNetwork(lambda can_id, data: None)
    fast = network.send_periodic(0x701, b"\x05", 0.020)
    assert network.due_tasks(10.0) == [fast]  # a new task is due at once
    assert network.due_tasks(10.019) == []
    assert network.due_tasks(10.020) == [fast]
    slow = network.send_periodic(0x702, b"\x05", 0.050)
    assert network.due_tasks(10.021) == [slow]  # added between two heartbeats: due at once
    assert network.due_tasks(10.040) == [fast]
    fast.stop()
    assert network.due_tasks(10.060) == [] and network.tasks == [slow]
    assert network.due_tasks(10.072) == [slow]
