"""Spatial algebra on CasADi matrices (Featherstone, with Pinocchio's conventions).

Conventions, identical to Pinocchio:
- a motion vector is ``[v; w]`` (linear first, then angular), 6x1;
- a force vector is ``[f; n]`` (force first, then moment), 6x1;
- a placement ``(R, p)`` maps coordinates in the child frame to the parent frame:
  ``x_parent = R @ x_child + p``.
Every function works on `casadi.SX`, `casadi.MX` and `casadi.DM` alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

Matrix = ca.SX | ca.MX | ca.DM


def skew(x: Matrix) -> Matrix:
    """Return the 3x3 matrix ``[x]_x`` such that ``[x]_x y = x × y``."""
    return ca.vertcat(
        ca.horzcat(0, -x[2], x[1]),
        ca.horzcat(x[2], 0, -x[0]),
        ca.horzcat(-x[1], x[0], 0),
    )


@dataclass(frozen=True)
class Placement:
    """A rigid placement (element of SE(3)): rotation ``R`` (3x3) and translation ``p`` in [m]."""

    R: Matrix
    p: Matrix

    @staticmethod
    def from_pinocchio(placement: object) -> Placement:
        """Convert a numeric `pin.SE3` into a constant placement."""
        rotation, translation = np.asarray(placement.rotation), np.asarray(placement.translation)
        return Placement(ca.DM(rotation), ca.DM(translation))

    def compose(self, other: Placement) -> Placement:
        """Return ``self * other``."""
        return Placement(ca.mtimes(self.R, other.R), ca.mtimes(self.R, other.p) + self.p)

    def inverse(self) -> Placement:
        """Return ``self^{-1}``."""
        return Placement(self.R.T, -ca.mtimes(self.R.T, self.p))

    def act_point(self, x: Matrix) -> Matrix:
        """Map a point from child to parent coordinates, in [m]."""
        return ca.mtimes(self.R, x) + self.p

    def act_motion(self, m: Matrix) -> Matrix:
        """Express a child-frame motion ``[v; w]`` in the parent frame."""
        w = ca.mtimes(self.R, m[3:6])
        return ca.vertcat(ca.mtimes(self.R, m[0:3]) + ca.cross(self.p, w), w)

    def act_inv_motion(self, m: Matrix) -> Matrix:
        """Express a parent-frame motion ``[v; w]`` in the child frame."""
        w = m[3:6]
        return ca.vertcat(ca.mtimes(self.R.T, m[0:3] - ca.cross(self.p, w)), ca.mtimes(self.R.T, w))

    def act_force(self, f: Matrix) -> Matrix:
        """Express a child-frame force ``[f; n]`` in the parent frame."""
        lin = ca.mtimes(self.R, f[0:3])
        return ca.vertcat(lin, ca.mtimes(self.R, f[3:6]) + ca.cross(self.p, lin))


def cross_motion(v: Matrix, m: Matrix) -> Matrix:
    """Motion cross product ``v × m`` (Featherstone's ``crm``), both ``[lin; ang]``."""
    return ca.vertcat(ca.cross(v[3:6], m[0:3]) + ca.cross(v[0:3], m[3:6]), ca.cross(v[3:6], m[3:6]))


def cross_force(v: Matrix, f: Matrix) -> Matrix:
    """Force cross product ``v ×* f`` (Featherstone's ``crf``)."""
    return ca.vertcat(ca.cross(v[3:6], f[0:3]), ca.cross(v[3:6], f[3:6]) + ca.cross(v[0:3], f[0:3]))


@dataclass(frozen=True)
class SpatialInertia:
    """Rigid-body inertia about the origin of the frame it is expressed in.

    ``mass`` in [kg], ``h = mass * c`` first moment in [kg m] (``c`` the centre of mass),
    ``I`` the 3x3 rotational inertia about the frame origin in [kg m^2]. This form is
    closed under addition, which is what composite-inertia sums need.
    """

    mass: float | Matrix
    h: Matrix
    I: Matrix  # noqa: E741 (the usual symbol)

    @staticmethod
    def of_body(
        mass: float, com: np.ndarray, inertia_com: np.ndarray, placement: Placement
    ) -> SpatialInertia:
        """Inertia of a body (mass [kg], centre of mass [m] and rotational inertia about it
        [kg m^2], all in the body frame) expressed in the parent frame of ``placement``.

        ``I_o = R Ic R^T - m [c_o]_x^2`` with ``c_o = R c + p`` (parallel-axis theorem).
        """
        c_o = placement.act_point(ca.DM(com))
        cx = skew(c_o)
        rot = ca.mtimes([placement.R, ca.DM(inertia_com), placement.R.T])
        return SpatialInertia(mass, mass * c_o, rot - mass * ca.mtimes(cx, cx))

    def __add__(self, other: SpatialInertia) -> SpatialInertia:
        return SpatialInertia(self.mass + other.mass, self.h + other.h, self.I + other.I)

    def times(self, m: Matrix) -> Matrix:
        """Momentum ``Y m`` of a motion ``m = [v; w]``: ``[m v + w × h; I w + h × v]``."""
        v, w = m[0:3], m[3:6]
        linear = self.mass * v + ca.cross(w, self.h)
        return ca.vertcat(linear, ca.mtimes(self.I, w) + ca.cross(self.h, v))
