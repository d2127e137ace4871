"""The API warms its params checker up in the background at start (``Settings.api_warm_up``),
as a worker warms its runner up: the checker module's ``warm_up()``, here
``tests/server/warm_runner.py``'s, which records its calls."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
import warm_runner
from fresh_loop import run_in_fresh_loop

from server.api.app import create_app
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.settings import Settings

WARM_CHECKER = "warm_runner:run_motion"  # any callable of the module stands for the checker


def _lifespan_warm_up(tmp_path: Path, **overrides: object) -> object:
    """Run the app's lifespan; the warm-up thread it started (joined), or None."""
    settings = Settings(data_dir=tmp_path, cpu_latency_device="", **overrides)
    db = Database(make_engine(settings))
    upgrade(db.engine)
    app = create_app(settings, db)
    assert app.state.warm_up is None  # nothing before the lifespan

    async def run() -> object:
        async with app.router.lifespan_context(app):
            thread = app.state.warm_up
            if thread is not None:
                thread.join(10)
                assert not thread.is_alive()
            return thread

    return run_in_fresh_loop(run())


def test_the_api_warms_its_params_checker_up_once_in_the_background(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    warm_runner.CALLS.clear()
    with caplog.at_level(logging.INFO, logger="server.api.app"):
        thread = _lifespan_warm_up(tmp_path, params_checker=WARM_CHECKER)
    assert thread is not None and thread.name == "api-warm-up" and thread.daemon
    assert warm_runner.CALLS == ["warm_up"]
    assert f"warmed up {WARM_CHECKER} in" in caplog.text


@pytest.mark.parametrize(
    "overrides",
    [
        {"params_checker": WARM_CHECKER, "api_warm_up": False},
        {"params_checker": "service_runner:check_params"},  # its module has no warm_up
    ],
    ids=["turned-off", "no-hook"],
)
def test_no_warm_up_when_turned_off_or_the_checker_has_none(
    tmp_path: Path, overrides: dict[str, object]
) -> None:
    warm_runner.CALLS.clear()
    assert _lifespan_warm_up(tmp_path, **overrides) is None
    assert warm_runner.CALLS == []


def test_a_failing_warm_up_is_logged_and_the_api_starts(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    warm_runner.CALLS.clear()
    warm_runner.FAIL = True
    try:
        with caplog.at_level(logging.ERROR, logger="server.api.app"):
            assert _lifespan_warm_up(tmp_path, params_checker=WARM_CHECKER) is not None
    finally:
        warm_runner.FAIL = False
    assert warm_runner.CALLS == ["warm_up"]
    assert f"warm-up of {WARM_CHECKER} failed" in caplog.text


def test_the_setting_is_on_by_default_and_read_from_the_environment(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("EXO_API_WARM_UP", raising=False)
    assert Settings().api_warm_up is True
    monkeypatch.setenv("EXO_API_WARM_UP", "0")
    assert Settings().api_warm_up is False
