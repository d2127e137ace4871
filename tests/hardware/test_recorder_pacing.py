"""BLF recording read back exactly, and the pacing loop."""

from __future__ import annotations

import time
from pathlib import Path

import can
from can_rig import Rig

from hardware.canbus.recorder import _CHECK_CLOCK_EVERY, BlfRecorder
from hardware.pacing import CyclePacer


def test_blf_recording_reads_back_exactly(rig: Rig, tmp_path: Path) -> None:
    path = tmp_path / "traffic.blf"
    recorder = BlfRecorder(path)
    rig.exchange.recorder = recorder
    rig.cycle(50)
    rig.exchange.recorder = None
    pending = list(recorder._pending)
    assert recorder.close() == recorder.frames_recorded == len(pending) >= 50 * 46
    back = list(can.LogReader(str(path)))
    assert len(back) == len(pending)
    for message, (timestamp, channel, cob_id, data, fd, brs, error, rx) in zip(
        back, pending, strict=True
    ):
        assert (message.arbitration_id, bytes(message.data), message.is_fd) == (cob_id, data, fd)
        assert (message.channel, message.is_rx, message.bitrate_switch) == (channel, rx, brs)
        assert message.is_error_frame == error
        assert abs(message.timestamp - timestamp) < 1e-5


def test_the_recorder_writes_in_idle_time_within_its_limit(tmp_path: Path) -> None:
    """The idle hook looks at the clock every _CHECK_CLOCK_EVERY frames and stops once its
    time is up: with the time already up it writes one such chunk, with time left it writes
    on (no wall-clock bound here: a loaded machine preempts any process for milliseconds;
    bench/can_cycle.py --record measures the loop with recording on)."""
    recorder = BlfRecorder(tmp_path / "idle.blf")
    message = can.Message(arbitration_id=0x181, data=bytes(8))
    for _ in range(100_000):
        recorder.record(0, message, True, 0.0)
    assert recorder.write_pending(time.perf_counter()) == _CHECK_CLOCK_EVERY
    assert recorder.write_pending(time.perf_counter() - 1.0) == _CHECK_CLOCK_EVERY
    written = recorder.write_pending(time.perf_counter() + 0.002)
    assert _CHECK_CLOCK_EVERY <= written < 100_000 - 2 * _CHECK_CLOCK_EVERY
    assert recorder.write_pending(None) == 100_000 - 2 * _CHECK_CLOCK_EVERY - written
    assert recorder.close() == 100_000


def test_pacing_keeps_the_period_and_counts_misses() -> None:
    idle_calls = []
    with CyclePacer(0.002, idle=idle_calls.append) as pacer:
        for k in range(60):
            pacer.wait()
            if k == 30:
                time.sleep(0.007)  # overrun: three deadlines pass
    stats = pacer.stats()
    assert stats.cycles == 60
    assert 0.0019 < stats.period_median_s < 0.0021
    assert stats.missed >= 3
    assert stats.period_max_s >= 0.007
    assert idle_calls and 0.0 < stats.cpu_share < 1.0
