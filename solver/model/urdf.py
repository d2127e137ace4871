"""URDF text of the tree abstraction, with box and cylinder visuals a 3D viewer can show."""

from __future__ import annotations

from xml.etree import ElementTree as ET

from solver.model.description import Description, Joint, Link, Shape

_COLOURS = {
    "pelvis": "0.35 0.38 0.45 1",
    "backpack_link": "0.2 0.45 0.7 1",
    "default": "0.75 0.75 0.78 1",
    "foot": "0.25 0.25 0.25 1",
}


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _visual(parent: ET.Element, shape: Shape, colour: str) -> None:
    visual = ET.SubElement(parent, "visual")
    ET.SubElement(visual, "origin", xyz=_fmt(shape.origin_m), rpy="0 0 0")
    geometry = ET.SubElement(visual, "geometry")
    if shape.kind == "box":
        ET.SubElement(geometry, "box", size=_fmt(shape.size_m))
    else:
        radius, length = shape.size_m
        ET.SubElement(geometry, "cylinder", radius=f"{radius:.9g}", length=f"{length:.9g}")
    material = ET.SubElement(visual, "material", name=f"colour_{colour.replace(' ', '_')}")
    ET.SubElement(material, "color", rgba=colour)


def _link(root: ET.Element, link: Link) -> None:
    element = ET.SubElement(root, "link", name=link.name)
    inertial = ET.SubElement(element, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(list(link.inertial.com_m)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{link.inertial.mass_kg:.12g}")
    i = link.inertial.inertia_kgm2
    ET.SubElement(
        inertial,
        "inertia",
        ixx=f"{i[0, 0]:.12g}",
        ixy=f"{i[0, 1]:.12g}",
        ixz=f"{i[0, 2]:.12g}",
        iyy=f"{i[1, 1]:.12g}",
        iyz=f"{i[1, 2]:.12g}",
        izz=f"{i[2, 2]:.12g}",
    )
    kind = "foot" if link.name.endswith("_foot") else link.name
    for shape in link.shapes:
        _visual(element, shape, _COLOURS.get(kind, _COLOURS["default"]))


def _joint(root: ET.Element, joint: Joint) -> None:
    element = ET.SubElement(root, "joint", name=joint.name, type=joint.type)
    ET.SubElement(element, "parent", link=joint.parent)
    ET.SubElement(element, "child", link=joint.child)
    ET.SubElement(element, "origin", xyz=_fmt(joint.origin_m), rpy="0 0 0")
    if joint.type == "fixed":
        return
    ET.SubElement(element, "axis", xyz=_fmt(joint.axis))
    assert joint.range is not None
    ET.SubElement(
        element,
        "limit",
        lower=f"{joint.range.lower:.9g}",
        upper=f"{joint.range.upper:.9g}",
        effort=f"{joint.effort:.9g}",
        velocity=f"{joint.velocity:.9g}",
    )


def to_urdf(description: Description, robot_name: str = "recupera_reha") -> str:
    """URDF XML of the description; the root link is the pelvis (add a free flyer to load)."""
    root = ET.Element("robot", name=robot_name)
    for link in description.links:
        _link(root, link)
    for frame in description.frames:
        ET.SubElement(root, "link", name=frame)
    for joint in description.joints:
        _joint(root, joint)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
