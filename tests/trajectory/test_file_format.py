"""Trajectory file: identical round trip, deterministic bytes, refusal of other versions and
corrupted files, readable with numpy and json alone."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from solved import solved

from solver.errors import InvalidTrajectoryFile
from solver.trajectory import FORMAT_VERSION, from_bytes, load, save, to_bytes

pytestmark = pytest.mark.slow


def _rewrite(payload: bytes, entry: str, change) -> bytes:
    source = zipfile.ZipFile(io.BytesIO(payload))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            target.writestr(info, change(data) if info.filename == entry else data)
    return out.getvalue()


def test_saved_and_reloaded_trajectory_is_identical(tmp_path) -> None:
    trajectory = solved("sit")
    path = tmp_path / "sit.traj"
    payload = save(trajectory, path)
    reloaded = load(path)
    assert reloaded.same_as(trajectory)
    assert to_bytes(reloaded) == payload  # deterministic: same content, same bytes


def test_same_as_sees_a_one_ulp_change() -> None:
    trajectory = solved("sit")
    changed = from_bytes(to_bytes(trajectory))
    changed.tau[3, 4] = np.nextafter(changed.tau[3, 4], np.inf)
    assert not changed.same_as(trajectory)


def test_another_version_is_refused() -> None:
    def bump(data: bytes) -> bytes:
        meta = json.loads(data)
        meta["version"] = FORMAT_VERSION + 1
        return json.dumps(meta).encode()

    payload = _rewrite(to_bytes(solved("sit")), "meta.json", bump)
    with pytest.raises(InvalidTrajectoryFile, match="file version 2 is not supported"):
        from_bytes(payload)


def test_a_changed_array_is_refused_as_corrupted() -> None:
    def flip(data: bytes) -> bytes:
        return data[:-1] + bytes([data[-1] ^ 0x01])

    payload = _rewrite(to_bytes(solved("sit")), "q.npy", flip)
    with pytest.raises(InvalidTrajectoryFile, match="array 'q' is corrupted"):
        from_bytes(payload)


def test_truncated_or_foreign_bytes_are_refused() -> None:
    payload = to_bytes(solved("sit"))
    with pytest.raises(InvalidTrajectoryFile, match="corrupted or truncated"):
        from_bytes(payload[: len(payload) // 2])
    with pytest.raises(InvalidTrajectoryFile):
        from_bytes(b"not a trajectory")


def test_outside_reader_needs_only_numpy_and_json(tmp_path) -> None:
    trajectory = solved("sit")
    path = tmp_path / "sit.traj"
    save(trajectory, path)
    with np.load(path, allow_pickle=False) as arrays, zipfile.ZipFile(path) as archive:
        meta = json.loads(archive.read("meta.json"))
        np.testing.assert_array_equal(arrays["q"], trajectory.q)
    assert meta["format"] == "recupera-reha-trajectory" and meta["version"] == 1
    assert meta["arrays"]["tau"]["shape"] == [trajectory.knots, 20]
