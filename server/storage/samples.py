"""Packing of session-log sample batches: ``n_samples x n_channels`` float32, row-major."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def pack_samples(rows: Sequence[Sequence[float]], n_channels: int) -> bytes:
    """Pack ``rows`` (one per sample, ``n_channels`` values each) as little-endian float32."""
    array = np.asarray(rows, dtype="<f4")
    if array.ndim != 2 or array.shape[1] != n_channels:
        raise ValueError(f"expected rows of {n_channels} values, got shape {array.shape}")
    return array.tobytes()


def unpack_samples(blob: bytes, n_channels: int) -> list[list[float]]:
    """Inverse of :func:`pack_samples`."""
    return np.frombuffer(blob, dtype="<f4").reshape(-1, n_channels).astype(float).tolist()
