"""Turning what a runner returns (NumPy scalars, tuples, non-finite floats) into JSON."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from numbers import Integral, Real
from typing import Any


def json_safe(value: Any) -> Any:
    """``value`` as plain JSON types; non-finite floats become the strings "inf", "-inf", "nan".

    Raises ``TypeError`` naming the type of anything else, rather than storing it mangled.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, Integral):
        return int(value)
    if isinstance(value, Real):
        number = float(value)
        return number if math.isfinite(number) else str(number)
    if hasattr(value, "item") and getattr(value, "shape", None) == ():  # NumPy bool_ etc.
        return json_safe(value.item())
    if isinstance(value, Mapping):
        return {str(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, Sequence | set | frozenset) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        return [json_safe(item) for item in items]
    raise TypeError(f"cannot store a {type(value).__name__} as JSON")
