"""BLF recording read back exactly, and the pacing loop."""

from __future__ import annotations

import os
import signal
import struct
import time
from pathlib import Path

import can
import pytest
from can_rig import Rig

from hardware.canbus.blf_writer import WRITER_NICE, pack_chunk, unpack_chunks
from hardware.canbus.recorder import _CHECK_CLOCK_EVERY, BlfRecorder
from hardware.errors import RecordingFailed
from hardware.pacing import CPU_LATENCY_DEVICE, CyclePacer, request_cpu_latency


def test_blf_recording_reads_back_exactly(rig: Rig, tmp_path: Path) -> None:
    path = tmp_path / "traffic.blf"
    recorder = BlfRecorder(path)
    rig.exchange.recorder = recorder
    rig.cycle(50)
    rig.exchange.recorder = None
    pending = recorder.pending()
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


def _frames(n: int) -> list[can.Message]:
    return [
        can.Message(
            arbitration_id=0x181 + k % 20,
            data=k.to_bytes(4, "little") * 4,
            is_fd=True,
            bitrate_switch=k % 2 == 0,
        )
        for k in range(n)
    ]


def test_the_loop_never_waits_for_the_writer_and_nothing_is_lost(tmp_path: Path) -> None:
    """With the writer process stopped (SIGSTOP) the pipe fills; handing over 100k frames
    still returns at once each time, and once the writer runs again close() writes all."""
    path = tmp_path / "stalled.blf"
    recorder = BlfRecorder(path)
    os.kill(recorder._process.pid, signal.SIGSTOP)
    try:
        frames = _frames(100_000)
        longest_s = 0.0
        for k, message in enumerate(frames):
            recorder.record(k % 6, message, k % 3 == 0, 1.0e9 + k * 1e-5)
            if k % 50 == 49:
                start = time.perf_counter()
                assert recorder.write_pending(start + 1.0) == 50
                longest_s = max(longest_s, time.perf_counter() - start)
        assert recorder.frames_handed_over == 100_000
        assert len(recorder._unsent) > 0  # the pipe is full: the rest waits in the loop
    finally:
        os.kill(recorder._process.pid, signal.SIGCONT)
    assert longest_s < 0.05  # one non-blocking write (a blocking one would never return)
    assert recorder.close() == 100_000
    back = list(can.LogReader(str(path)))
    assert [bytes(m.data) for m in back] == [bytes(m.data) for m in frames]
    assert [m.channel for m in back[:12]] == [k % 6 for k in range(12)]
    assert [m.is_rx for m in back[:6]] == [k % 3 == 0 for k in range(6)]


def test_the_writer_runs_below_the_api_and_the_supervisor(tmp_path: Path) -> None:
    recorder = BlfRecorder(tmp_path / "nice.blf")
    deadline = time.monotonic() + 20.0
    while os.getpriority(os.PRIO_PROCESS, recorder._process.pid) < WRITER_NICE:
        assert time.monotonic() < deadline, "the writer never lowered its priority"
        time.sleep(0.01)
    assert recorder.close() == 0


def test_a_writer_that_died_is_reported_at_close(tmp_path: Path) -> None:
    recorder = BlfRecorder(tmp_path / "killed.blf")
    os.kill(recorder._process.pid, signal.SIGKILL)
    recorder._process.wait(10.0)
    for k, message in enumerate(_frames(2000)):
        recorder.record(0, message, True, float(k))
        recorder.write_pending()
    with pytest.raises(RecordingFailed, match="2000 frames recorded, None written") as error:
        recorder.close()
    assert error.value.path == str(tmp_path / "killed.blf") and error.value.recorded == 2000


def test_the_recorder_packs_in_idle_time_within_its_limit(tmp_path: Path) -> None:
    """The idle hook looks at the clock every _CHECK_CLOCK_EVERY frames and stops once its
    time is up: with the time already up it packs one such chunk, with time left it packs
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


def test_unpacking_keeps_an_incomplete_chunk_for_later() -> None:
    first = [(12.5, 3, 0x2A1, bytes(range(12)), True, False, False, True)]
    second = [(13.5, 4, 0x181, bytes(8), False, False, False, False)] * 3
    stream = bytearray()
    pack_chunk(stream, first)
    pack_chunk(stream, second)
    whole = bytes(stream)
    partial = bytearray(whole[:-5])
    assert list(unpack_chunks(partial)) == first
    assert bytes(partial) == whole[len(whole) - len(partial) - 5 : -5]
    partial += whole[-5:]
    assert list(unpack_chunks(partial)) == second
    assert partial == bytearray()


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


def test_pacing_holds_the_cpu_latency_request_while_it_runs(tmp_path: Path) -> None:
    # the request's write and its end, on a plain file in place of the kernel's device
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    with CyclePacer(0.002, latency_device=str(device)) as pacer:
        fd = pacer._latency_fd
        assert fd is not None and device.read_bytes() == struct.pack("i", 0)
        pacer.wait()
    assert pacer._latency_fd is None and pacer.stats().low_latency
    assert not _open_on(fd, device)  # closed: the kernel ends the request with the file
    # a device that cannot be opened: the loop runs without it and says so
    with CyclePacer(0.002, latency_device=str(tmp_path / "absent" / "device")) as pacer:
        pacer.wait()
    assert not pacer.stats().low_latency
    assert request_cpu_latency(None) is None


@pytest.mark.skipif(
    not os.access(CPU_LATENCY_DEVICE, os.W_OK), reason="the PM QoS device needs root"
)
def test_pacing_sets_the_kernels_cpu_latency_to_zero() -> None:
    with CyclePacer(0.002) as pacer:
        fd = pacer._latency_fd
        assert fd is not None and _open_on(fd, Path(CPU_LATENCY_DEVICE))  # ours is held
        # the kernel answers a read with the strictest request in force (any process's):
        # 0 us, which ours asks for
        with open(CPU_LATENCY_DEVICE, "rb") as device:
            assert struct.unpack("i", device.read(4))[0] == 0
        pacer.wait()
    assert pacer.stats().low_latency and not _open_on(fd, Path(CPU_LATENCY_DEVICE))


def _open_on(fd: int, path: Path) -> bool:
    """Whether this process's file descriptor ``fd`` is open on ``path`` (Linux /proc)."""
    try:
        return os.readlink(f"/proc/self/fd/{fd}") == str(path.resolve())
    except OSError:
        return False
