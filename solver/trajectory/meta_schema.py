"""Schema of a trajectory file's ``meta.json`` and of its arrays, checked before any use.

A file that parses as JSON can still be malformed (a key missing, a list where an object
belongs, ``"version": true``); every such case is refused as
:class:`~solver.errors.InvalidTrajectoryFile` naming the offending key, never as a
``KeyError`` or ``TypeError`` from deeper code. JSON has no inf or NaN: non-finite numbers
are written as ``null`` (:func:`finite_json`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from solver.errors import InvalidTrajectoryFile

KINDS = ("sit", "stand", "walk")
STATS_TYPES: dict[str, tuple[type, ...]] = {
    "backend": (str,),
    "converged": (bool,),
    "iterations": (int,),
    "solve_time_s": (int, float, type(None)),
    "cost": (int, float, type(None)),
    "paper_cost": (int, float, type(None)),
    "extra": (dict,),
}


def finite_json(value: Any) -> Any:
    """``value`` with every non-finite float (inf, NaN) replaced by None, for strict JSON."""
    if isinstance(value, dict):
        return {key: finite_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _expect(meta: dict[str, Any], key: str, types: tuple[type, ...]) -> Any:
    if key not in meta:
        raise InvalidTrajectoryFile(f"meta.json lacks {key!r}")
    value = meta[key]
    if isinstance(value, bool) and bool not in types:
        raise InvalidTrajectoryFile(f"meta.json {key!r} must not be a boolean")
    if not isinstance(value, types):
        raise InvalidTrajectoryFile(f"meta.json {key!r} has type {type(value).__name__}")
    return value


def _strings(meta: dict[str, Any], key: str) -> list[str]:
    values = _expect(meta, key, (list,))
    if not all(isinstance(item, str) for item in values):
        raise InvalidTrajectoryFile(f"meta.json {key!r} must be a list of strings")
    return values


def check_meta(meta: Any, arrays: tuple[str, ...]) -> None:
    """Refuse a ``meta.json`` whose keys or value types differ from docs/trajectory-format.md
    (the format and version themselves are checked by the reader first)."""
    if _expect(meta, "kind", (str,)) not in KINDS:
        raise InvalidTrajectoryFile(f"meta.json 'kind' {meta['kind']!r} is not one of {KINDS}")
    for key in ("phases", "sole_frames", "joint_names"):
        _strings(meta, key)
    for key in ("params", "targets"):
        _expect(meta, key, (dict,))
    _expect(meta, "model_identity", (str,))
    _expect(meta, "validation", (dict, type(None)))
    stats = _expect(meta, "stats", (dict,))
    if set(stats) != set(STATS_TYPES):
        raise InvalidTrajectoryFile(
            f"meta.json 'stats' keys {sorted(stats)} are not {sorted(STATS_TYPES)}"
        )
    for key, types in STATS_TYPES.items():
        _expect(stats, key, types)
    entries = _expect(meta, "arrays", (dict,))
    for name in arrays:
        entry = _expect(entries, name, (dict,))
        _expect(entry, "file", (str,))
        _expect(entry, "sha256", (str,))
        shape = _expect(entry, "shape", (list,))
        if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape):
            raise InvalidTrajectoryFile(f"array {name!r} shape {shape!r} is not a list of sizes")


def check_shapes(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Refuse arrays that disagree on N (= number of phase labels) or on the sole count."""
    n, soles = len(meta["phases"]), len(meta["sole_frames"])
    q, v = arrays["q"], arrays["v"]
    expected = {
        "time_s": (n + 1,),
        "q": (n + 1, q.shape[-1]),
        "v": (n + 1, v.shape[-1]),
        "a": (n, v.shape[-1]),
        "tau": (n, len(meta["joint_names"])),
        "contact_wrench": (n, soles, 6),
        "in_contact": (n, soles),
    }
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            raise InvalidTrajectoryFile(
                f"array {name!r} has shape {arrays[name].shape}, but "
                f"{n} phase labels and {soles} soles need {shape}"
            )
        wanted = np.bool_ if name == "in_contact" else np.float64
        if arrays[name].dtype != wanted:
            raise InvalidTrajectoryFile(
                f"array {name!r} has dtype {arrays[name].dtype}, expected {np.dtype(wanted)}"
            )
