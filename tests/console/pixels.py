"""Reading a screenshot's pixels: is the 3D preview drawn, not only its DOM present?"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

# The preview's mechanism colours (console/preview/scene.py): spine legs and the
# hip/ankle levers and rods.
SPINE_BLUE = (37, 99, 235)
ROD_ORANGE = (234, 120, 20)


# Where the mechanism stands in the preview, as fractions of its width and height (left,
# top, right, bottom): clear of viser's panel (top right), its notices (top left) and its
# axes logo (bottom left), whose blues and oranges would pass for the mechanism's.
MECHANISM_BOX = (0.30, 0.30, 0.53, 0.95)


def count_colour(
    png: bytes,
    colour: tuple[int, int, int],
    tolerance: int = 40,
    box: tuple[float, float, float, float] = MECHANISM_BOX,
) -> int:
    """Number of pixels within ``tolerance`` (per channel) of ``colour`` inside ``box``."""
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    height, width = pixels.shape[:2]
    left, top, right, bottom = box
    pixels = pixels[
        int(top * height) : int(bottom * height), int(left * width) : int(right * width)
    ]
    close = np.abs(pixels - np.array(colour, dtype=np.int16)) <= tolerance
    return int(close.all(axis=-1).sum())
