"""The API holds a 0 us CPU wake-up latency request while it runs (docs/service.md, "The
cold-core cost"): in its lifespan, so ``exo up`` and ``uvicorn --factory`` both do. A plain
file stands in for the kernel's ``/dev/cpu_dma_latency``."""

from __future__ import annotations

import logging
import os
import struct
from pathlib import Path

import pytest
from fresh_loop import run_in_fresh_loop
from service_harness import prepare_service

from hardware.pacing import CPU_LATENCY_DEVICE
from server.api.app import create_app
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.settings import Settings


def _open_fds_on(pid: int, path: Path) -> list[str]:
    """The file descriptors of process ``pid`` open on ``path``."""
    fds = Path(f"/proc/{pid}/fd")
    return [fd.name for fd in fds.iterdir() if os.path.realpath(fd) == str(path.resolve())]


def _app(tmp_path: Path, device: str | None) -> tuple[object, Database]:
    # no warm-up thread of the solver in this process (tests/server/test_service_warm_up.py)
    settings = Settings(data_dir=tmp_path, cpu_latency_device=device, api_warm_up=False)
    db = Database(make_engine(settings))
    upgrade(db.engine)
    return create_app(settings, db), db


def test_the_setting_defaults_to_the_kernels_device_and_empty_turns_it_off(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("EXO_CPU_LATENCY_DEVICE", raising=False)
    assert Settings().cpu_latency_device == CPU_LATENCY_DEVICE
    monkeypatch.setenv("EXO_CPU_LATENCY_DEVICE", "")
    assert Settings().cpu_latency_device is None
    monkeypatch.setenv("EXO_CPU_LATENCY_DEVICE", "/run/other")
    assert Settings().cpu_latency_device == "/run/other"


def test_the_lifespan_holds_the_request_and_ends_it(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    app, _db = _app(tmp_path, str(device))
    assert app.state.cpu_latency_held is False

    async def run() -> None:
        async with app.router.lifespan_context(app):
            assert app.state.cpu_latency_held is True
            assert device.read_bytes() == struct.pack("i", 0)  # 0 us, native 32-bit
            assert len(_open_fds_on(os.getpid(), device)) == 1  # held while the API runs
        assert app.state.cpu_latency_held is False
        assert _open_fds_on(os.getpid(), device) == []  # closed: the kernel ends the request

    run_in_fresh_loop(run())


@pytest.mark.parametrize("device", [None, "absent/cpu_dma_latency"], ids=["off", "not-writable"])
def test_without_the_request_the_api_still_runs(
    tmp_path: Path, device: str | None, caplog: pytest.LogCaptureFixture
) -> None:
    app, _db = _app(tmp_path, None if device is None else str(tmp_path / device))

    async def run() -> None:
        async with app.router.lifespan_context(app):
            assert app.state.cpu_latency_held is False

    with caplog.at_level(logging.WARNING, logger="server.api.app"):
        run_in_fresh_loop(run())
    # turned off: silent; asked for but refused (not root): said so
    assert ("without a CPU latency request" in caplog.text) == (device is not None)
    assert not (tmp_path / "absent").exists()


def test_the_uvicorn_factory_holds_it_while_it_serves(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    service = prepare_service(tmp_path, cpu_latency_device=str(device))
    service.start_server()
    try:
        assert device.read_bytes() == struct.pack("i", 0)
        assert len(_open_fds_on(service.server.pid, device)) == 1
    finally:
        service.stop()
