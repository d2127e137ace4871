"""The encoder noise: seeded, Gaussian of the documented deviation, continuous over blocks."""

from __future__ import annotations

import numpy as np

from hardware.sim.drive import NOISE_COUNTS
from hardware.sim.encoder_noise import BLOCK, EncoderNoise


def test_the_noise_is_seeded_and_of_its_deviation() -> None:
    first, again = EncoderNoise(NOISE_COUNTS, 3), EncoderNoise(NOISE_COUNTS, 3)
    drawn = np.array([first.sample() for _ in range(20 * BLOCK)])
    assert drawn.tolist() == [again.sample() for _ in range(20 * BLOCK)]
    assert drawn.tolist() != [EncoderNoise(NOISE_COUNTS, 4).sample() for _ in range(20 * BLOCK)]
    # 5120 samples: the deviation within 5 %, the mean within 4 standard errors of 0
    assert abs(drawn.std() / NOISE_COUNTS - 1.0) < 0.05
    assert abs(drawn.mean()) < 4 * NOISE_COUNTS / np.sqrt(drawn.size)
    # the blocks are one stream: numpy's generator drawing everything at once gives it
    expected = np.random.default_rng(3).normal(0.0, NOISE_COUNTS, 20 * BLOCK)
    np.testing.assert_allclose(drawn, expected, rtol=0, atol=0)


def test_draw_and_sample_take_from_one_stream() -> None:
    """``draw`` (the drives' hot path) and ``sample`` interleaved: numpy's stream, in order,
    across block boundaries."""
    noise = EncoderNoise(NOISE_COUNTS, 5)
    drawn = [noise.draw() if k % 3 else noise.sample() for k in range(3 * BLOCK + 7)]
    expected = np.random.default_rng(5).normal(0.0, NOISE_COUNTS, 4 * BLOCK)[: len(drawn)]
    np.testing.assert_allclose(drawn, expected, rtol=0, atol=0)
