"""Packing of named float series (plot data) into one compact blob.

Format: ``npz`` (NumPy zip, deflated) of float32 arrays, one per name. float32 keeps
~7 significant digits, ample for plots; the solver's full-precision data lives in the
trajectory file itself.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np


def pack_series(series: Mapping[str, Sequence[float]]) -> bytes:
    """Pack ``series`` (name -> samples) into an npz blob."""
    buffer = io.BytesIO()
    arrays = {name: np.asarray(values, dtype=np.float32) for name, values in series.items()}
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def unpack_series(blob: bytes) -> dict[str, list[float]]:
    """Inverse of :func:`pack_series`, as plain lists."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as archive:
        return {name: archive[name].astype(float).tolist() for name in archive.files}
