"""Encoder noise of the simulated drives: seeded Gaussian samples [counts], drawn in blocks.

One generator for the whole robot (the drives draw from it in poll order, as from one
stream). ``random.gauss`` per sample cost 1.6 us a drive and cycle in Python; a block of
``BLOCK`` samples from numpy's generator costs about that once per ``BLOCK`` samples, so a
sample is a list read. A block is small enough that refilling it (a few microseconds) never
weighs on one cycle. The blocks are chained into one C iterator: :attr:`EncoderNoise.draw`
(its ``__next__``) takes a sample without a Python call (timeit, 2026-12-17 at load 8: 87 ns,
where the list read of a Python ``sample()`` took 297 ns).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

BLOCK = 256  # samples drawn per refill


class EncoderNoise:
    """Gaussian samples of standard deviation ``sigma_counts`` [counts] from ``seed``."""

    def __init__(self, sigma_counts: float, seed: int) -> None:
        self.sigma_counts = sigma_counts
        self._generator = np.random.default_rng(seed)
        self._stream = itertools.chain.from_iterable(self._blocks())
        self.draw = self._stream.__next__  # draw() -> the next sample [counts], as sample()

    def _blocks(self) -> Iterator[list[float]]:
        while True:
            yield self._generator.normal(0.0, self.sigma_counts, BLOCK).tolist()

    def sample(self) -> float:
        """The next sample [counts] (the same stream as :attr:`draw`)."""
        return next(self._stream)
