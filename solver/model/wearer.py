"""Human wearer from stature and body mass, after de Leva's anthropometric table.

Source: P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
Journal of Biomechanics 29(9):1223-1230, 1996, Table 4 (male values). Segment lengths are
scaled from the table's reference subject (stature 1.741 m); masses are fractions of body
mass; centres of mass are fractions of segment length from the proximal end (cranial end
for the trunk); radii of gyration are fractions of segment length.
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.model.errors import InvalidWearer

DE_LEVA_REFERENCE_STATURE_M = 1.741

# Bounds within which the exoskeleton is meant to fit and carry a wearer (docs/model.md).
STATURE_RANGE_M = (1.45, 2.00)
BODY_MASS_RANGE_KG = (40.0, 120.0)


@dataclass(frozen=True)
class Segment:
    """One row of de Leva's table: length in m at the reference stature, fractions otherwise."""

    length_m: float
    mass_fraction: float
    com_fraction: float
    radii_fraction: tuple[float, float, float]  # sagittal, transverse, longitudinal


# de Leva 1996, Table 4, male. Trunk split into upper, middle and lower (pelvis) parts.
DE_LEVA_MALE: dict[str, Segment] = {
    "head": Segment(0.2429, 0.0694, 0.5976, (0.362, 0.376, 0.312)),
    "upper_trunk": Segment(0.1707, 0.1596, 0.2999, (0.716, 0.454, 0.659)),
    "middle_trunk": Segment(0.2155, 0.1633, 0.4502, (0.482, 0.383, 0.468)),
    "lower_trunk": Segment(0.1457, 0.1117, 0.6115, (0.615, 0.551, 0.587)),
    "upper_arm": Segment(0.2817, 0.0271, 0.5772, (0.285, 0.269, 0.158)),
    "forearm": Segment(0.2689, 0.0162, 0.4574, (0.276, 0.265, 0.121)),
    "hand": Segment(0.0862, 0.0061, 0.7900, (0.628, 0.513, 0.401)),
    "thigh": Segment(0.4222, 0.1416, 0.4095, (0.329, 0.329, 0.149)),
    "shank": Segment(0.4340, 0.0433, 0.4459, (0.255, 0.249, 0.103)),
    "foot": Segment(0.2581, 0.0137, 0.4415, (0.257, 0.245, 0.124)),
}


@dataclass(frozen=True)
class Wearer:
    """A wearer of given stature (m) and body mass (kg); validated on construction."""

    height_m: float
    body_mass_kg: float

    def __post_init__(self) -> None:
        for field, value, (lower, upper), unit in (
            ("height", self.height_m, STATURE_RANGE_M, "m"),
            ("body mass", self.body_mass_kg, BODY_MASS_RANGE_KG, "kg"),
        ):
            if not lower <= value <= upper:
                raise InvalidWearer(field, value, lower, upper, unit)

    def segment_length_m(self, segment: str) -> float:
        """Length of a segment in m, scaled by stature from de Leva's reference subject."""
        return DE_LEVA_MALE[segment].length_m * self.height_m / DE_LEVA_REFERENCE_STATURE_M

    def segment_mass_kg(self, segment: str) -> float:
        """Mass of one segment in kg."""
        return DE_LEVA_MALE[segment].mass_fraction * self.body_mass_kg
