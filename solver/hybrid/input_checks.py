"""Validation of the arrays that enter the hybrid model: shape, real numbers, finite."""

from __future__ import annotations

import numpy as np

from solver.hybrid.errors import InvalidInput

_KINDS = {
    "U": "text",
    "S": "bytes",
    "c": "complex numbers",
    "O": "non-numeric values",
    "b": "booleans",
}


def real_vector(name: str, value: object, size: int) -> np.ndarray:
    """``value`` as a float array of shape (size,); InvalidInput for anything else."""
    try:
        raw = np.asarray(value)
    except ValueError as error:  # ragged nested sequences
        raise InvalidInput(name, f"expected {size} real numbers: {error}") from error
    if raw.dtype.kind not in "iuf":
        kind = _KINDS.get(raw.dtype.kind, raw.dtype.name)
        raise InvalidInput(name, f"expected {size} real numbers, got {kind}")
    if raw.shape != (size,):
        raise InvalidInput(name, f"expected {size} values, got shape {raw.shape}")
    array = raw.astype(float, copy=False)
    if not np.isfinite(array).all():
        raise InvalidInput(name, "holds NaN or infinite values")
    return array


_FLOAT64 = np.dtype(np.float64)


def is_fast_vector(value: object, size: int = 20) -> bool:
    """True for a native float64 numpy array of shape (size,): copied into the compiled
    cycle's buffers as it is, its values checked there."""
    return type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (size,)
