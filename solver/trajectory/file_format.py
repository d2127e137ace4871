"""Versioned trajectory file: a deterministic zip of ``.npy`` arrays plus ``meta.json``.

Layout (docs/trajectory-format.md): ``meta.json`` (UTF-8 JSON: format name, version, shapes,
sha256 of every array file, metadata) and one ``<name>.npy`` per array of
:class:`~solver.trajectory.trajectory.Trajectory`. ``numpy.load`` reads the arrays and
``json`` the metadata, so an outside script needs nothing else. Entries carry a fixed
timestamp, so the same trajectory always gives the same bytes (and content hash).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from solver.errors import InvalidTrajectoryFile
from solver.trajectory.meta_schema import check_meta, check_shapes, finite_json
from solver.trajectory.trajectory import SolverStats, Trajectory

FORMAT_NAME = "recupera-reha-trajectory"
FORMAT_VERSION = 1
META_ENTRY = "meta.json"
_FIXED_TIME = (1980, 1, 1, 0, 0, 0)
# What a damaged archive can raise from zipfile/zlib/numpy before our own checks see it:
# a corrupt deflate stream (zlib.error), a flipped compression method (NotImplementedError),
# a flipped encryption flag (RuntimeError), a truncated entry (EOFError), a name missing from
# the directory (KeyError), a malformed .npy header (ValueError), a short read (OSError).
_DAMAGE = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    zlib.error,
    NotImplementedError,
    RuntimeError,
    EOFError,
    KeyError,
    ValueError,
    OSError,
)


def _npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return buffer.getvalue()


def _write_entry(archive: zipfile.ZipFile, name: str, payload: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=_FIXED_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    archive.writestr(info, payload)


def to_bytes(trajectory: Trajectory) -> bytes:
    """Serialise a trajectory to the versioned file format (deterministic bytes)."""
    arrays = {name: _npy_bytes(getattr(trajectory, name)) for name in Trajectory.ARRAYS}
    meta = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "kind": trajectory.kind,
        "phases": list(trajectory.phases),
        "sole_frames": list(trajectory.sole_frames),
        "joint_names": list(trajectory.joint_names),
        "params": trajectory.params,
        "targets": trajectory.targets,
        "model_identity": trajectory.model_identity,
        "stats": trajectory.stats.to_dict(),
        "validation": trajectory.validation,
        "arrays": {
            name: {
                "file": f"{name}.npy",
                "shape": list(getattr(trajectory, name).shape),
                "sha256": hashlib.sha256(payload).hexdigest(),
            }
            for name, payload in arrays.items()
        },
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        _write_entry(
            archive,
            META_ENTRY,
            json.dumps(finite_json(meta), sort_keys=True, indent=1, allow_nan=False).encode(),
        )
        for name, payload in arrays.items():
            _write_entry(archive, f"{name}.npy", payload)
    return buffer.getvalue()


def _read_meta(archive: zipfile.ZipFile) -> dict[str, Any]:
    if META_ENTRY not in archive.namelist():
        raise InvalidTrajectoryFile(f"no {META_ENTRY} entry; not a trajectory file")
    try:
        meta = json.loads(archive.read(META_ENTRY).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InvalidTrajectoryFile(f"{META_ENTRY} is not valid JSON: {error}") from error
    if not isinstance(meta, dict):
        raise InvalidTrajectoryFile(f"{META_ENTRY} is a {type(meta).__name__}, not an object")
    if meta.get("format") != FORMAT_NAME:
        raise InvalidTrajectoryFile(f"format {meta.get('format')!r} is not {FORMAT_NAME!r}")
    version = meta.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise InvalidTrajectoryFile(
            f"file version {version!r} is not supported; this reader reads version {FORMAT_VERSION}"
        )
    check_meta(meta, Trajectory.ARRAYS)
    return meta


def _read_array(archive: zipfile.ZipFile, name: str, entry: dict[str, Any]) -> np.ndarray:
    payload = archive.read(entry["file"])
    if hashlib.sha256(payload).hexdigest() != entry["sha256"]:
        raise InvalidTrajectoryFile(f"array {name!r} is corrupted (sha256 mismatch)")
    array = np.lib.format.read_array(io.BytesIO(payload), allow_pickle=False)
    if list(array.shape) != entry["shape"]:
        raise InvalidTrajectoryFile(
            f"array {name!r} has shape {array.shape}, expected {entry['shape']}"
        )
    return array


def from_bytes(payload: bytes) -> Trajectory:
    """Read a trajectory; raises InvalidTrajectoryFile for another format/version or damage
    (and for nothing else, whatever the bytes)."""
    try:
        with zipfile.ZipFile(io.BytesIO(payload)) as archive:
            meta = _read_meta(archive)
            arrays = {
                name: _read_array(archive, name, meta["arrays"][name]) for name in Trajectory.ARRAYS
            }
        check_shapes(meta, arrays)
        return Trajectory(
            kind=meta["kind"],
            phases=tuple(meta["phases"]),
            sole_frames=tuple(meta["sole_frames"]),
            joint_names=tuple(meta["joint_names"]),
            params=meta["params"],
            targets=meta["targets"],
            model_identity=meta["model_identity"],
            stats=SolverStats.from_dict(meta["stats"]),
            validation=meta["validation"],
            **arrays,
        )
    except _DAMAGE as error:
        raise InvalidTrajectoryFile(f"corrupted or truncated file ({error!r})") from error


def save(trajectory: Trajectory, path: str | Path) -> bytes:
    """Write a trajectory file to ``path``; returns the bytes written."""
    payload = to_bytes(trajectory)
    Path(path).write_bytes(payload)
    return payload


def load(path: str | Path) -> Trajectory:
    """Read a trajectory file (see :func:`from_bytes`)."""
    return from_bytes(Path(path).read_bytes())
