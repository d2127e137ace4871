"""solver.memo.Memo: bounded, least recently used dropped, exceptions not kept."""

from __future__ import annotations

import threading

import pytest

from solver.memo import Memo


def test_a_memo_computes_each_key_once_and_drops_the_least_recently_used() -> None:
    memo: Memo[str, int] = Memo(2)
    calls: list[str] = []

    def value(key: str) -> int:
        calls.append(key)
        return len(calls)

    assert memo.get("a", lambda: value("a")) == 1
    assert memo.get("b", lambda: value("b")) == 2
    assert memo.get("a", lambda: value("a")) == 1  # kept, and now the most recent
    assert memo.get("c", lambda: value("c")) == 3  # drops b, the least recently used
    assert len(memo) == 2
    assert memo.get("a", lambda: value("a")) == 1
    assert memo.get("b", lambda: value("b")) == 4  # computed again
    assert calls == ["a", "b", "c", "b"]
    memo.clear()
    assert len(memo) == 0


def test_a_failed_computation_is_not_kept() -> None:
    memo: Memo[str, int] = Memo(4)

    def fail() -> int:
        raise RuntimeError("no value")

    with pytest.raises(RuntimeError):
        memo.get("a", fail)
    assert len(memo) == 0
    assert memo.get("a", lambda: 7) == 7


def test_a_memo_serves_threads_and_stays_bounded() -> None:
    memo: Memo[int, int] = Memo(8)
    errors: list[BaseException] = []

    def use(offset: int) -> None:
        try:
            for i in range(500):
                key = (i + offset) % 20
                assert memo.get(key, lambda k=key: k * k) == key * key
        except BaseException as error:  # reported by the main thread
            errors.append(error)

    threads = [threading.Thread(target=use, args=(n,)) for n in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors and len(memo) == 8


def test_a_memo_holds_at_least_one_value() -> None:
    with pytest.raises(ValueError):
        Memo(0)
