"""Rigid-body inertial parameters: primitive shapes and the parallel-axis combination."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vector3 = NDArray[np.float64]
Matrix3 = NDArray[np.float64]


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one body, expressed in its link frame.

    ``mass_kg`` in kg, ``com_m`` the centre of mass in m, ``inertia_kgm2`` the 3x3 rotational
    inertia about the centre of mass in kg m^2, axes of the link frame.
    """

    mass_kg: float
    com_m: Vector3
    inertia_kgm2: Matrix3

    def combined_with(self, other: Inertial) -> Inertial:
        """Inertial of two bodies rigidly joined (parallel-axis theorem about the joint CoM)."""
        mass = self.mass_kg + other.mass_kg
        com = (self.mass_kg * self.com_m + other.mass_kg * other.com_m) / mass
        inertia = np.zeros((3, 3))
        for part in (self, other):
            d = part.com_m - com
            inertia += part.inertia_kgm2 + part.mass_kg * (d @ d * np.eye(3) - np.outer(d, d))
        return Inertial(mass, com, inertia)


def box_inertial(mass_kg: float, size_m: tuple[float, float, float], com_m: Vector3) -> Inertial:
    """Solid cuboid of edge lengths ``size_m`` (x, y, z) in m, centred on ``com_m``."""
    sx, sy, sz = size_m
    diagonal = mass_kg / 12.0 * np.array([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])
    return Inertial(mass_kg, np.asarray(com_m, dtype=float), np.diag(diagonal))


def gyration_inertial(
    mass_kg: float, length_m: float, radii_fraction: tuple[float, float, float], com_m: Vector3
) -> Inertial:
    """Segment inertia from radii of gyration given as fractions of its length.

    ``radii_fraction`` = (sagittal, transverse, longitudinal) as tabulated by de Leva (1996);
    for a segment whose long axis is the link z axis, sagittal rotation is about y and
    transverse about x: Ixx = m (r_t L)^2, Iyy = m (r_s L)^2, Izz = m (r_l L)^2.
    """
    sagittal, transverse, longitudinal = radii_fraction
    diagonal = mass_kg * (length_m * np.array([transverse, sagittal, longitudinal])) ** 2
    return Inertial(mass_kg, np.asarray(com_m, dtype=float), np.diag(diagonal))
