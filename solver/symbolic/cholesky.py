"""Tree-sparse Cholesky factorisation ``M = L^T L`` of the mass matrix (RBDA Sec. 6.5).

``L`` is lower triangular and ``L[i, j] != 0`` only when DoF ``j`` is DoF ``i`` or one of its
ancestors, so factorising and solving cost O(nv d^2) and O(nv d) for a tree of depth ``d``
instead of O(nv^3) and O(nv^2): small symbolic expressions for a free flyer + 20 joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from solver.symbolic.spatial import Matrix


def _ancestors(dof_parent: tuple[int, ...], k: int) -> list[int]:
    chain, i = [], dof_parent[k]
    while i >= 0:
        chain.append(i)
        i = dof_parent[i]
    return chain


@dataclass(frozen=True)
class TreeCholesky:
    """The factor ``L`` of ``M = L^T L`` stored as ``{(i, j): L_ij}`` on the tree sparsity."""

    L: dict[tuple[int, int], Matrix]
    dof_parent: tuple[int, ...]

    @staticmethod
    def factor(M: Matrix, dof_parent: tuple[int, ...]) -> TreeCholesky:
        """Factorise a symmetric positive-definite ``M`` whose sparsity follows ``dof_parent``."""
        n = len(dof_parent)
        L = {}
        for i in range(n):
            L[i, i] = M[i, i]
            for j in _ancestors(dof_parent, i):
                L[i, j] = M[i, j]
        for k in reversed(range(n)):
            L[k, k] = ca.sqrt(L[k, k])
            chain = _ancestors(dof_parent, k)
            for i in chain:
                L[k, i] = L[k, i] / L[k, k]
            for index, i in enumerate(chain):
                for j in chain[index:]:
                    L[i, j] = L[i, j] - L[k, i] * L[k, j]
        return TreeCholesky(L, dof_parent)

    def solve_transposed(self, b: Matrix) -> Matrix:
        """``L^{-T} b`` for a column ``b`` (back substitution, leaves first)."""
        z = [b[i] for i in range(len(self.dof_parent))]
        for i in reversed(range(len(z))):
            z[i] = z[i] / self.L[i, i]
            for j in _ancestors(self.dof_parent, i):
                z[j] = z[j] - self.L[i, j] * z[i]
        return ca.vertcat(*z)

    def solve_lower(self, z: Matrix) -> Matrix:
        """``L^{-1} z`` for a column ``z`` (forward substitution, root first)."""
        x: list[Matrix] = []
        for i in range(len(self.dof_parent)):
            acc = z[i]
            for j in _ancestors(self.dof_parent, i):
                acc = acc - self.L[i, j] * x[j]
            x.append(acc / self.L[i, i])
        return ca.vertcat(*x)

    def solve(self, b: Matrix) -> Matrix:
        """``M^{-1} b`` for a column ``b``."""
        return self.solve_lower(self.solve_transposed(b))


def dense_cholesky_solve(A: Matrix, B: Matrix) -> Matrix:
    """``A^{-1} B`` for a small dense symmetric positive-definite ``A`` (n x n), ``B`` (n x m)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        diag = A[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.DM(0))
        L[j][j] = ca.sqrt(diag)
        for i in range(j + 1, n):
            off = A[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.DM(0))
            L[i][j] = off / L[j][j]
    columns = []
    for c in range(B.shape[1]):
        y: list[Matrix] = []
        for i in range(n):
            y.append((B[i, c] - sum((L[i][k] * y[k] for k in range(i)), ca.DM(0))) / L[i][i])
        x: list[Matrix] = [None] * n
        for i in reversed(range(n)):
            rest = sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.DM(0))
            x[i] = (y[i] - rest) / L[i][i]
        columns.append(ca.vertcat(*x))
    return ca.horzcat(*columns)
