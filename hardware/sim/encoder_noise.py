"""Encoder noise of the simulated drives: seeded Gaussian samples [counts], drawn in blocks.

One generator for the whole robot (the drives draw from it in poll order, as from one
stream). ``random.gauss`` per sample cost 1.6 us a drive and cycle in Python; a block of
``BLOCK`` samples from numpy's generator costs about that once per ``BLOCK`` samples, so a
sample is a list read. A block is small enough that refilling it (a few microseconds) never
weighs on one cycle.
"""

from __future__ import annotations

import numpy as np

BLOCK = 256  # samples drawn per refill


class EncoderNoise:
    """Gaussian samples of standard deviation ``sigma_counts`` [counts] from ``seed``."""

    def __init__(self, sigma_counts: float, seed: int) -> None:
        self.sigma_counts = sigma_counts
        self._generator = np.random.default_rng(seed)
        self._block: list[float] = []
        self._next = 0

    def sample(self) -> float:
        """The next sample [counts]."""
        k = self._next
        if k == len(self._block):
            self._block = self._generator.normal(0.0, self.sigma_counts, BLOCK).tolist()
            k = 0
        self._next = k + 1
        return self._block[k]
