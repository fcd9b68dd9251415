"""Reading the nUPS-passive convention from a URDF's XML.

The convention (see ``models/urdf/upspu.urdf.xacro``):

* each loop closure is a pair of frames ``closing_<name>_1`` (on the leg's
  tip) and ``closing_<name>_2`` (on the platform), as onshape-to-robot names
  them;
* the actuated joints are the ones named in ``<transmission>`` elements, as
  ROS marks them.

The XML is parsed with :mod:`defusedxml`, which refuses entity declarations
(so a "billion laughs" file cannot expand) and external entities.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from xml.etree.ElementTree import Element

import defusedxml.ElementTree as SafeET
from defusedxml import DefusedXmlException, EntitiesForbidden

from upspu_pin.errors import ConventionError, ModelFileError

_CLOSING = re.compile(r"^closing_(?P<name>.+)_(?P<side>[12])$")


@dataclass(frozen=True)
class UrdfConvention:
    """What a URDF declares under the convention.

    Attributes:
        robot_name: The ``<robot name>``.
        closures: Loop-closure names, each with frames ``closing_<name>_1`` and ``_2``.
        actuated_joints: Joints named by transmissions, in file order.
        joints: Every joint name in the file.
        links: Every link name in the file.
    """

    robot_name: str
    closures: tuple[str, ...]
    actuated_joints: tuple[str, ...]
    joints: tuple[str, ...]
    links: tuple[str, ...]


def parse_xml(text: str | bytes, *, source: str) -> Element:
    """Parse XML safely, refusing entity declarations and external entities.

    A document type declaration without entities is allowed; an external DTD
    it names is never fetched.

    Raises:
        ModelFileError: The XML is not well formed or declares entities.
    """
    try:
        return SafeET.fromstring(text)  # type: ignore[no-any-return]
    except EntitiesForbidden as exc:
        kind = f"the external entity {exc.name!r} ({exc.sysid})" if exc.sysid else (
            f"the entity {exc.name!r}"
        )
        raise ModelFileError(
            source,
            f"refused unsafe XML: it declares {kind}; entity declarations are not allowed "
            "(they can expand without bound or read other files)",
        ) from exc
    except DefusedXmlException as exc:
        raise ModelFileError(source, f"refused unsafe XML ({type(exc).__name__}: {exc})") from exc
    except SafeET.ParseError as exc:
        raise ModelFileError(source, f"XML is not well formed: {exc}") from exc


def read_convention(text: str, *, source: str) -> UrdfConvention:
    """Read closures and transmissions from URDF text.

    Args:
        text: The URDF.
        source: Where it came from, for error messages.

    Raises:
        ModelFileError: Bad XML, or not a ``<robot>``.
        ConventionError: No closing frames, a frame without its partner, no
            transmissions, or a transmission naming a joint that does not exist.
    """
    root = parse_xml(text, source=source)
    if root.tag != "robot":
        raise ModelFileError(source, f"root element is <{root.tag}>, expected <robot>")
    links = tuple(e.get("name", "") for e in root.findall("link"))
    joints = tuple(e.get("name", "") for e in root.findall("joint"))
    frames = set(links) | set(joints)
    sides: dict[str, set[str]] = {}
    for frame in sorted(frames):
        match = _CLOSING.match(frame)
        if match:
            sides.setdefault(match["name"], set()).add(match["side"])
    if not sides:
        raise ConventionError(
            f"{source}: no loop-closure frames closing_<name>_1 / closing_<name>_2", links
        )
    for name, found in sorted(sides.items()):
        if found != {"1", "2"}:
            missing = f"closing_{name}_{'2' if '1' in found else '1'}"
            raise ConventionError(
                f"{source}: loop-closure frame closing_{name}_{min(found)} "
                f"has no partner {missing}",
                sorted(f for f in frames if f.startswith("closing_")),
            )
    check_numbers(root, source=source)
    _check_axes(root, source=source)
    actuated: list[str] = []
    for transmission in root.findall("transmission"):
        for joint in transmission.findall("joint"):
            joint_name = joint.get("name", "")
            if joint_name not in joints:
                raise ConventionError(
                    f"{source}: transmission {transmission.get('name', '?')!r} names joint "
                    f"{joint_name!r}, which does not exist",
                    joints,
                )
            if joint_name not in actuated:
                actuated.append(joint_name)
    if not actuated:
        raise ConventionError(
            f"{source}: no <transmission> marks an actuated joint", joints
        )
    return UrdfConvention(
        robot_name=root.get("name", ""),
        closures=tuple(_natural_sorted(sides)),
        actuated_joints=tuple(actuated),
        joints=joints,
        links=links,
    )


#: The numeric attributes of a URDF, by element, each with the largest magnitude
#: allowed (origins [m], masses [kg], inertias [kg m^2], limits, sizes [m]).
#: urdfdom accepts NaN and infinity in some of them (a NaN mass only prints
#: ``Error:`` lines and drops the visual); a huge origin makes every leg
#: length NaN. Both are refused here, before Pinocchio sees the file.
NUMERIC_ATTRIBUTES: dict[str, tuple[tuple[str, ...], float]] = {
    "origin": (("xyz", "rpy"), 1e6),
    "mass": (("value",), 1e12),
    "inertia": (("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1e15),
    "limit": (("lower", "upper", "effort", "velocity"), 1e12),
    "box": (("size",), 1e6),
    "cylinder": (("radius", "length"), 1e6),
    "sphere": (("radius",), 1e6),
    "mesh": (("scale",), 1e6),
    "dynamics": (("damping", "friction"), 1e12),
}


def check_numbers(root: Element, *, source: str) -> None:
    """Every numeric attribute of :data:`NUMERIC_ATTRIBUTES` is finite, not too large, masses >= 0.

    Raises:
        ModelFileError: The first bad value, with its element and attribute.
    """
    for tag, (names, bound) in NUMERIC_ATTRIBUTES.items():
        for element in root.iter(tag):
            for name in names:
                text = element.get(name)
                if text is None:
                    continue
                try:
                    values = [float(t) for t in text.split()]
                except ValueError:
                    continue  # not numbers: urdfdom says so, with its own message
                bad = not all(math.isfinite(v) and abs(v) <= bound for v in values)
                if bad or (tag == "mass" and any(v < 0 for v in values)):
                    limit = "a finite number >= 0" if tag == "mass" else "finite numbers"
                    raise ModelFileError(
                        source, f"<{tag} {name}=\"{text[:60]}\">: expected {limit} of magnitude "
                        f"<= {bound:g}",
                    )


def _check_axes(root: Element, *, source: str) -> None:
    """A moving joint's ``<axis xyz>`` must not be zero (urdfdom accepts it)."""
    for joint in root.findall("joint"):
        axis = joint.find("axis")
        if joint.get("type") not in ("revolute", "continuous", "prismatic") or axis is None:
            continue
        try:
            xyz = [float(t) for t in axis.get("xyz", "1 0 0").split()]
        except ValueError:
            continue  # not numbers: urdfdom says so, with its own message
        if len(xyz) == 3 and all(math.isfinite(v) for v in xyz) and not any(xyz):
            raise ConventionError(
                f"{source}: joint {joint.get('name', '?')!r} has the zero axis xyz=\"0 0 0\"",
                [f"{joint.get('name', '?')} axis {axis.get('xyz')}"],
            )


def _natural_sorted(names: object) -> list[str]:
    def key(s: str) -> list[object]:
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]

    return sorted(names, key=key)  # type: ignore[call-overload, no-any-return]
