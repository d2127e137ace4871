"""The API-supervisor channel over a real Unix domain socket."""

from __future__ import annotations

import itertools
import socket
import stat
import threading
from pathlib import Path
from typing import Any

import pytest
from fresh_loop import run_in_fresh_loop

from server.supervisor.channel import (
    ChannelClient,
    ChannelError,
    ChannelServer,
    CommandRefused,
    SupervisorUnavailable,
    socket_path,
)


def _handler(command: str, args: dict[str, Any]) -> Any:
    if command == "echo":
        return args
    if command == "refuse":
        raise CommandRefused("not_armed", "arm first", {"state": "inactive"})
    raise RuntimeError("boom")


@pytest.fixture
def served(tmp_path: Path):
    counter = itertools.count()
    server = ChannelServer(socket_path(tmp_path), _handler, lambda: {"n": next(counter)})
    yield server, ChannelClient(server.path, timeout_s=2.0)
    server.close()


def test_commands_answer_results_and_refusals(served) -> None:
    _, client = served
    assert client.call("echo", a=1, b=[2.5, "x"]) == {"a": 1, "b": [2.5, "x"]}
    with pytest.raises(CommandRefused) as refused:
        client.call("refuse")
    assert (refused.value.code, refused.value.details) == ("not_armed", {"state": "inactive"})
    with pytest.raises(CommandRefused, match="internal_error: RuntimeError"):
        client.call("anything else")
    assert client.call("echo", still="serving") == {"still": "serving"}


def test_the_event_loop_call_answers_as_the_threaded_one(served) -> None:
    """The stop routes' path (``call_async``): same results, refusals and errors."""
    _, client = served

    async def calls() -> list[Any]:
        first = await client.call_async("echo", a=1, b=[2.5, "x"])
        with pytest.raises(CommandRefused) as refused:
            await client.call_async("refuse")
        return [first, refused.value.code, refused.value.details]

    assert run_in_fresh_loop(calls()) == [
        {"a": 1, "b": [2.5, "x"]},
        "not_armed",
        {"state": "inactive"},
    ]


def test_the_event_loop_call_names_a_missing_or_silent_supervisor(tmp_path: Path) -> None:
    missing = ChannelClient(socket_path(tmp_path), timeout_s=0.5)
    with pytest.raises(SupervisorUnavailable, match=r"not reachable at .*supervisor\.sock"):
        run_in_fresh_loop(missing.call_async("stop"))
    silent = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # accepts, never answers
    silent.bind(str(socket_path(tmp_path)))
    silent.listen()
    try:
        with pytest.raises(SupervisorUnavailable, match="no answer in time"):
            run_in_fresh_loop(missing.call_async("stop", timeout_s=0.2))
    finally:
        silent.close()


def test_the_socket_is_private_to_the_service_user(served) -> None:
    server, _ = served
    assert stat.S_IMODE(server.path.stat().st_mode) == 0o600


def test_concurrent_callers_each_get_their_own_answer(served) -> None:
    _, client = served
    answers: dict[int, Any] = {}

    def call(i: int) -> None:
        answers[i] = client.call("echo", i=i)

    threads = [threading.Thread(target=call, args=(i,)) for i in range(16)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(5)
    assert answers == {i: {"i": i} for i in range(16)}


def test_telemetry_streams_until_the_client_stops(served) -> None:
    _, client = served
    stream = client.subscribe(period_s=0.01)
    first = [next(stream)["n"] for _ in range(5)]
    stream.close()
    assert first == sorted(first) and len(set(first)) == 5


def test_no_supervisor_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(SupervisorUnavailable, match=r"not reachable at .*supervisor\.sock"):
        ChannelClient(socket_path(tmp_path), timeout_s=0.5).call("status")


def test_a_stale_socket_of_a_killed_supervisor_is_replaced(tmp_path: Path) -> None:
    path = socket_path(tmp_path)
    path.write_bytes(b"")  # what a kill -9 leaves behind
    server = ChannelServer(path, _handler, dict)
    try:
        assert ChannelClient(path).call("echo", ok=True) == {"ok": True}
    finally:
        server.close()
    assert not path.exists()


def test_a_socket_path_too_long_for_the_kernel_is_named(tmp_path: Path) -> None:
    deep = tmp_path / ("d" * 120)
    deep.mkdir()
    with pytest.raises(ChannelError, match="longer than the 107 bytes"):
        ChannelServer(socket_path(deep), _handler, dict)
