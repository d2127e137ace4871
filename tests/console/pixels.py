"""Reading a screenshot's pixels: is the 3D preview drawn, not only its DOM present?"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

# The preview's mechanism colours (console/preview/scene.py): spine legs and the
# hip/ankle levers and rods.
SPINE_BLUE = (37, 99, 235)
ROD_ORANGE = (234, 120, 20)


def count_colour(png: bytes, colour: tuple[int, int, int], tolerance: int = 40) -> int:
    """Number of pixels within ``tolerance`` (per channel) of ``colour`` in a PNG."""
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    close = np.abs(pixels - np.array(colour, dtype=np.int16)) <= tolerance
    return int(close.all(axis=-1).sum())
