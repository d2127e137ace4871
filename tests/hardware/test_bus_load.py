"""Bus-load figures against hand calculations, and the budget of layouts."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from hardware.canbus.bus_load import (
    LOAD_LIMIT,
    check_budget,
    classic_frame_bits,
    fd_frame_bits,
    frame_time_s,
    layout_budget,
)
from hardware.canbus.settings import CanSettings
from hardware.errors import BusOverloaded

CLASSIC, FD = (1_000_000, None), (1_000_000, 5_000_000)


def test_classic_frame_by_hand() -> None:
    # 8 bytes: 34 + 64 + 13 + floor(97 / 4) = 135 bits, 135 us at 1 Mbit/s
    assert classic_frame_bits(8) == 135
    assert frame_time_s("classic", 8, *CLASSIC) == pytest.approx(135e-6)
    assert classic_frame_bits(0) == 55  # SYNC without counter
    assert classic_frame_bits(1) == 65


def test_fd_frame_by_hand() -> None:
    # nominal: 17 + 4 stuff + 12 = 33 bits; data: 69 + 17 stuff + 4 + 17 + 6 fixed + 1 = 114
    assert fd_frame_bits(8) == (33, 114)
    assert frame_time_s("fd", 8, *FD) == pytest.approx(55.8e-6)  # "about 56 us"
    assert fd_frame_bits(20)[1] > fd_frame_bits(16)[1] + 32  # CRC-21 above 16 bytes


def _max_rate(frames_time_s: float) -> float:
    return LOAD_LIMIT / frames_time_s


def test_41_frames_fit_one_classic_bus_up_to_about_125_hz() -> None:
    cycle = frame_time_s("classic", 0, *CLASSIC) + 40 * frame_time_s("classic", 8, *CLASSIC)
    assert 120 <= _max_rate(cycle) <= 130


def _drives_per_bus(protocol: str, rates: tuple, rate_hz: float) -> int:
    sync = frame_time_s("classic", 0, *CLASSIC)
    per_drive = 2 * frame_time_s(protocol, 8, *rates)
    return math.floor((LOAD_LIMIT / rate_hz - sync) / per_drive)


def test_at_1_khz_a_classic_bus_carries_two_drives_and_an_fd_bus_five() -> None:
    assert _drives_per_bus("classic", CLASSIC, 1000.0) == 2
    assert math.ceil(20 / 2) == 10
    assert _drives_per_bus("fd", FD, 1000.0) == 5
    assert math.ceil(20 / 5) == 4


def test_the_default_layout_runs_1_khz_within_budget() -> None:
    settings = CanSettings.default()
    budgets = check_budget(settings)
    assert settings.rate_hz == 1000.0
    assert sum(len(b.bus.drives) for b in budgets) == 20
    assert all(b.load <= LOAD_LIMIT for b in budgets)
    for b in budgets:  # SYNC, then per drive one 12-byte command and one 16-byte status frame
        assert b.payload_bytes == (1,) + (12, 16) * len(b.bus.drives)


def test_an_overloaded_layout_is_refused_naming_the_bus() -> None:
    settings = CanSettings.default()
    classic = tuple(replace(b, protocol="classic", data_bitrate=None) for b in settings.buses)
    with pytest.raises(BusOverloaded) as error:
        check_budget(replace(settings, buses=classic))
    assert error.value.bus in {"right_hip_knee", "left_hip_knee"}
    assert "right_hip_knee" in str(error.value) or "left_hip_knee" in str(error.value)


def test_load_scales_with_the_rate() -> None:
    low, high = (layout_budget(CanSettings.default().with_rate(r))[0] for r in (250, 1000))
    assert high.cycle_time_s == low.cycle_time_s
    assert high.load - high.heartbeat_time_per_s == pytest.approx(
        4 * (low.load - low.heartbeat_time_per_s)
    )
