"""The pivot sequence of the fixed-pattern K_u elimination (`ku_elimination`).

Its generated C is checked end to end against the reference cycle (test_compiled_cycle);
here the order itself: a permutation of rows and columns, factors that reproduce the matrix,
little fill on the hips' arrow pattern, and a typed refusal when no pivot is admissible.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from solver.hybrid import HybridModel
from solver.hybrid.ku_elimination import elimination_order
from solver.hybrid.loop_closure import LoopClosure


def _hip_pattern(hybrid: HybridModel) -> np.ndarray:
    """The structural pattern of S2_right_hip's 18 x 18 K_u (the arrow of a 3R2US)."""
    closure = LoopClosure(hybrid.tree.submechanisms[1], hybrid.tree.submechanisms[1].independent)
    return np.array(ca.DM(closure.split_K.sparsity_out(0), 1).full()) != 0


def _factors(
    values: np.ndarray, order: list[tuple[int, int]], filled: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """L (unit diagonal) and U in pivot order from a Gaussian elimination along ``order``."""
    n = len(order)
    a = np.where(filled, values, 0.0)
    rows, cols = [r for r, _ in order], [c for _, c in order]
    a = a[np.ix_(rows, cols)]
    lower, upper = np.eye(n), np.zeros((n, n))
    for k in range(n):
        upper[k, k:] = a[k, k:]
        lower[k + 1 :, k] = a[k + 1 :, k] / a[k, k]
        a[k + 1 :, k:] -= np.outer(lower[k + 1 :, k], a[k, k:])
    return lower, upper


def test_the_order_is_a_permutation_whose_factors_reproduce_K_u(hybrid: HybridModel) -> None:
    pattern = _hip_pattern(hybrid)
    assert pattern.shape == (18, 18) and pattern.sum() == 72
    values = np.where(pattern, np.random.default_rng(5).normal(size=pattern.shape), 0.0)
    order, filled = elimination_order(pattern, values)
    assert sorted(r for r, _ in order) == list(range(18))
    assert sorted(c for _, c in order) == list(range(18))
    assert (filled | ~pattern).all()  # the fill contains the pattern
    lower, upper = _factors(values, order, filled)
    rows, cols = [r for r, _ in order], [c for _, c in order]
    assert np.abs(lower @ upper - values[np.ix_(rows, cols)]).max() < 1e-12
    # the entries the elimination does not track stay zero: the fill is complete
    assert np.abs(np.where(filled[np.ix_(rows, cols)], 0.0, lower + upper)).max() == 0.0
    assert filled.sum() - pattern.sum() <= 2 * 18  # far from the dense 324 - 72


def test_every_pivot_passes_the_threshold_test(hybrid: HybridModel) -> None:
    pattern = _hip_pattern(hybrid)
    values = np.where(pattern, np.random.default_rng(6).normal(size=pattern.shape), 0.0)
    order, filled = elimination_order(pattern, values, ratio=0.1)
    lower, _ = _factors(values, order, filled)
    assert np.abs(lower).max() <= 10.0 + 1e-12  # |multiplier| <= 1 / ratio


def test_a_singular_pattern_is_refused() -> None:
    pattern = np.ones((3, 3), dtype=bool)
    pattern[:, 1] = False  # a column no pivot can take
    with pytest.raises(ValueError, match=r"^K_u pattern 3x3: no admissible pivot after 2$"):
        elimination_order(pattern, np.where(pattern, 1.0, 0.0) + np.eye(3) * 0.5)
