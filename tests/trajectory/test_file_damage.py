"""Damaged or malformed trajectory files are refused as InvalidTrajectoryFile, nothing else;
non-finite numbers are written as JSON null."""

from __future__ import annotations

import io
import json
import random
import zipfile

import numpy as np
import pytest

from solver.errors import InvalidTrajectoryFile
from solver.trajectory import SolverStats, Trajectory, from_bytes, to_bytes

N = 6


def _trajectory(validation: dict | None = None) -> Trajectory:
    rng = np.random.default_rng(0)
    stats = SolverStats(
        backend="fddp",
        converged=True,
        iterations=3,
        solve_time_s=0.1,
        cost=1.5,
        paper_cost=1.5,
        extra={"stop": 1e-4},
    )
    return Trajectory(
        kind="sit",
        time_s=np.arange(N + 1) * 0.03,
        q=rng.normal(size=(N + 1, 27)),
        v=rng.normal(size=(N + 1, 26)),
        a=rng.normal(size=(N, 26)),
        tau=rng.normal(size=(N, 20)),
        contact_wrench=rng.normal(size=(N, 2, 6)),
        in_contact=np.ones((N, 2), dtype=bool),
        phases=("sit",) * N,
        sole_frames=("right_sole", "left_sole"),
        joint_names=tuple(f"j{i}" for i in range(20)),
        params={"duration_s": 0.18},
        targets={"com_drop_m": 0.06},
        model_identity="abc",
        stats=stats,
        validation=validation,
    )


def _with_meta(change) -> bytes:
    source = zipfile.ZipFile(io.BytesIO(to_bytes(_trajectory())))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "meta.json":
                data = json.dumps(change(json.loads(data))).encode()
            target.writestr(info, data)
    return out.getvalue()


def test_random_bit_flips_raise_only_invalid_trajectory_file() -> None:
    payload, original = to_bytes(_trajectory()), _trajectory()
    rng = random.Random(4)
    for _ in range(300):
        damaged = bytearray(payload)
        bit = rng.randrange(8 * len(damaged))
        damaged[bit // 8] ^= 1 << (bit % 8)
        try:
            loaded = from_bytes(bytes(damaged))
        except InvalidTrajectoryFile:
            continue
        assert loaded.same_as(original)  # a flip in a field the reader ignores (timestamps)


def _drop_kind(meta: dict) -> dict:
    del meta["kind"]
    return meta


def _extra_stat(meta: dict) -> dict:
    meta["stats"]["surprise"] = 1
    return meta


def _bool_version(meta: dict) -> dict:
    meta["version"] = True
    return meta


def _short_phases(meta: dict) -> dict:
    meta["phases"] = meta["phases"][:-1]
    return meta


def _list_shape(meta: dict) -> dict:
    meta["arrays"]["q"]["shape"] = "7x27"
    return meta


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_drop_kind, "lacks 'kind'"),
        (lambda meta: [meta], "is a list, not an object"),
        (_extra_stat, "'stats' keys"),
        (_bool_version, "file version True is not supported"),
        (_short_phases, "5 phase labels"),
        (_list_shape, "shape"),
    ],
)
def test_malformed_metadata_is_refused_naming_the_problem(change, message: str) -> None:
    with pytest.raises(InvalidTrajectoryFile, match=message):
        from_bytes(_with_meta(change))


def test_non_finite_numbers_are_written_as_json_null() -> None:
    validation = {
        "passed": False,
        "checks": {"max_friction_ratio": {"value": float("inf"), "limit": 0.7, "passed": False}},
        "unavailable": {},
    }
    payload = to_bytes(_trajectory(validation))
    with zipfile.ZipFile(io.BytesIO(payload)) as archive:
        text = archive.read("meta.json").decode()
    assert "Infinity" not in text and "NaN" not in text
    meta = json.loads(text, parse_constant=lambda name: pytest.fail(name))
    assert meta["validation"]["checks"]["max_friction_ratio"]["value"] is None
    assert from_bytes(payload).validation["checks"]["max_friction_ratio"]["value"] is None
