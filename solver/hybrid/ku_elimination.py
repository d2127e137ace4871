"""A fixed-pattern sparse LU of every submechanism's K_u, generated as straight-line C.

K_u = dphi/du (constraints x dependent joints) has a fixed structural pattern: the 18 x 18
K_u of a 3R2US hip or ankle is 22 % nonzero (an arrow: the platform point's 3 columns reach
every row, each leg's columns only its own rows). `elimination_order` picks once, at build
time, a pivot sequence (r_k, c_k) by Markowitz's rule (fewest fill-ins) among the entries
that pass a threshold test, |a_rc| >= PIVOT_RATIO max_r' |a_r'c|, on K_u at the design pose
(y = 0), and tracks the fill. `ku_elimination_source` writes per submechanism

- ``int hy_ku_lu_<i>(double* A)``: LU in place of the dense column-major K_u along that
  sequence, touching only the pattern and its fill; it checks every pivot against the same
  threshold at run time and returns 0 as soon as one fails (NaN and zero columns fail too),
  so that the driver falls back to the dense LU with partial pivoting on an unmodified copy;
- ``void hy_ku_solve_<i>(const double* A, double* b)``: K_u x = b with those factors, the
  solution x (dependent-joint order) in place of b (constraint order), as ``hy_lu_solve``.

Both sit ahead of ``cycle_driver.c``, which calls them through ``hy_ku_lu`` / ``hy_ku_solve``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from solver.hybrid.loop_closure import LoopClosure
from solver.hybrid.spanning_tree import SpanningTree

PIVOT_RATIO = 0.1  # run-time threshold: |pivot| > PIVOT_RATIO * max |column entry|, else dense
DESIGN_NEWTON_STEPS = 30


def elimination_order(
    pattern: np.ndarray, values: np.ndarray, ratio: float = PIVOT_RATIO
) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Pivot sequence [(row, column), ...] and the filled pattern of the square ``pattern``.

    Markowitz's rule, (row count - 1)(column count - 1) smallest, among the structurally
    nonzero entries of the active submatrix whose magnitude in ``values`` (eliminated along)
    is at least ``ratio`` times the largest of their column; ties go to the larger ratio
    (to 2 decimals), then to the lower row and column.
    Raises ValueError if no entry of the active submatrix passes (singular at ``values``).
    """
    n = pattern.shape[0]
    filled, a = pattern.astype(bool).copy(), np.where(pattern, values, 0.0).astype(float)
    rows, cols, order = set(range(n)), set(range(n)), []
    for _ in range(n):
        best, best_key = None, None
        for c in cols:
            below = [r for r in rows if filled[r, c]]
            largest = max((abs(a[r, c]) for r in below), default=0.0)
            for r in below:
                if largest == 0.0 or abs(a[r, c]) < ratio * largest:
                    continue
                fill = (sum(filled[r, j] for j in cols) - 1) * (len(below) - 1)
                # the ratio rounded: last-bit differences of the design pose (libm) must
                # not change the order, hence the generated source and the library key
                key = (fill, -round(abs(a[r, c]) / largest, 2), r, c)
                if best_key is None or key < best_key:
                    best, best_key = (r, c), key
        if best is None:
            raise ValueError(f"K_u pattern {n}x{n}: no admissible pivot after {len(order)}")
        r, c = best
        rows.discard(r)
        cols.discard(c)
        for r2 in [r2 for r2 in rows if filled[r2, c]]:
            a[r2, c] /= a[r, c]
            for c2 in [c2 for c2 in cols if filled[r, c2]]:
                filled[r2, c2] = True
                a[r2, c2] -= a[r2, c] * a[r, c2]
        order.append(best)
    return order, filled


def _lu_c(i: int, n: int, order: list[tuple[int, int]], filled: np.ndarray) -> str:
    """C of the in-place LU of submechanism ``i`` along ``order`` with the ratio test."""
    at = lambda r, c: f"A[{r + c * n}]"  # noqa: E731 (column-major)
    lines = [f"static int hy_ku_lu_{i}(double* A) {{", "  double p, m, t;"]
    rows, cols = set(range(n)), set(range(n))
    for r, c in order:
        rows.discard(r)
        cols.discard(c)
        below = sorted(r2 for r2 in rows if filled[r2, c])
        right = sorted(c2 for c2 in cols if filled[r, c2])
        lines.append(f"  p = {at(r, c)}; m = 0.0;")
        lines += [f"  t = fabs({at(r2, c)}); if (t > m) m = t;" for r2 in below]
        lines.append("  if (!(fabs(p) > HY_PIVOT_RATIO * m)) return 0;  /* NaN fails too */")
        if below:
            lines.append("  p = 1.0 / p;")
        for r2 in below:
            lines.append(f"  {at(r2, c)} *= p;")
            lines += [f"  {at(r2, c2)} -= {at(r2, c)} * {at(r, c2)};" for c2 in right]
    lines += ["  return 1;", "}"]
    return "\n".join(lines)


def _solve_c(i: int, n: int, order: list[tuple[int, int]], filled: np.ndarray) -> str:
    """C of K_u x = b with the factors of `_lu_c` (b by constraint, x by dependent joint)."""
    at = lambda r, c: f"A[{r + c * n}]"  # noqa: E731
    lines = [f"static void hy_ku_solve_{i}(const double* A, double* b) {{", f"  double x[{n}];"]
    rows = set(range(n))
    for r, c in order:
        rows.discard(r)
        lines += [f"  b[{r2}] -= {at(r2, c)} * b[{r}];" for r2 in sorted(rows) if filled[r2, c]]
    done: list[int] = []
    for r, c in reversed(order):
        terms = "".join(f" - {at(r, c2)} * x[{c2}]" for c2 in done if filled[r, c2])
        lines.append(f"  x[{c}] = (b[{r}]{terms}) / {at(r, c)};")
        done.append(c)
    lines += [f"  b[{k}] = x[{k}];" for k in range(n)] + ["}"]
    return "\n".join(lines)


def _design_K_u(closure: LoopClosure) -> np.ndarray:
    """K_u at the submechanism's design pose: Newton from q = 0 with y = 0."""
    q = np.zeros(closure.n)
    free = list(closure.free)
    for _ in range(DESIGN_NEWTON_STEPS):
        K_u = np.array(closure.split_K(q)[0].full())
        step = np.linalg.lstsq(K_u, np.array(closure.phi(q).full()).ravel(), rcond=None)[0]
        if not np.all(np.isfinite(step)):
            break
        q[free] -= step
    return np.array(closure.split_K(q)[0].full())


def ku_elimination_source(tree: SpanningTree) -> str:
    """C of `hy_ku_lu_<i>` / `hy_ku_solve_<i>` of every numerical submechanism and the tables
    ``hy_ku_lu`` / ``hy_ku_solve`` (0 for the spine, which has its closed form)."""
    parts, lu, solve = ["#include <math.h>"], ["0"], ["0"]
    for i, sub in enumerate(tree.submechanisms[1:], start=1):
        closure = LoopClosure(sub, sub.independent)
        sparsity = closure.split_K.sparsity_out(0)
        pattern = np.array(ca.DM(sparsity, 1).full()) != 0
        order, filled = elimination_order(pattern, _design_K_u(closure))
        n = pattern.shape[0]
        parts += [_lu_c(i, n, order, filled), _solve_c(i, n, order, filled)]
        lu.append(f"hy_ku_lu_{i}")
        solve.append(f"hy_ku_solve_{i}")
    parts.append(f"static int (*const hy_ku_lu[HY_NSUB])(double*) = {{{', '.join(lu)}}};")
    parts.append(
        "static void (*const hy_ku_solve[HY_NSUB])(const double*, double*) = "
        f"{{{', '.join(solve)}}};"
    )
    return "\n".join(parts) + "\n"
