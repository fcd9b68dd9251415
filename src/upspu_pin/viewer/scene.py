"""The robot's shapes for the viewer, and where they are at a closed-chain pose.

The shapes are the URDF's visuals (cylinders, spheres, boxes, meshes), read
with Pinocchio's visual GeometryModel and placed by forward kinematics of the
full configuration from :func:`upspu_pin.inverse_kinematics`, so every leg
meets its socket. A URDF without visuals gets primitives instead: base and
platform discs, the passive column, and two cylinders per leg.

Meshcat paths, under the viewer's ``robot`` node: ``base``,
``passive/<link>``, ``platform/disc``, ``legs/<leg>/{u_joint, housing, rod,
socket}``; other links go to ``parts/<link>``. Each node holds a rigid
placement (animated); its ``shape`` child holds the geometry and a fixed
local transform (meshcat's cylinders lie along y, URDF's along z).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.kinematics.inverse import ClosedChainPose, socket_points

_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # Rx(+90 deg)
_MESH_SUFFIXES = (".stl", ".obj", ".dae")
_RULES = (
    (re.compile(r"^base_link$"), "base"),
    (re.compile(r"^platform$"), "platform/disc"),
    (re.compile(r"^passive_link_(\w+)$"), "passive/{0}"),
    (re.compile(r"^(leg\d+)_cross$"), "legs/{0}/u_joint"),
    (re.compile(r"^(leg\d+)_(housing|rod)$"), "legs/{0}/{1}"),
    (re.compile(r"^closing_(leg\d+)_2$"), "legs/{0}/socket"),
)


#: Camera direction from its target (world frame), distance in multiples of the
#: robot's reach (platform height or base radius), and vertical field of view [deg].
CAMERA_DIRECTION = (1.0, 0.75, 0.6)
CAMERA_DISTANCE = 3.4
CAMERA_FOV = 40.0


@dataclass(frozen=True)
class CameraView:
    """Where the viewer's camera is, in the world frame (z up).

    Attributes:
        target: The point looked at [m].
        position: The camera's position [m].
        fov: Vertical field of view [deg].
    """

    target: np.ndarray
    position: np.ndarray
    fov: float


def camera_view(robot: Robot, platform_center: np.ndarray) -> CameraView:
    """The camera for a robot whose platform centre is at ``platform_center`` [m].

    It looks at 0.6 of the way up to the platform centre, from ``CAMERA_DIRECTION``.
    """
    P = np.asarray(platform_center, dtype=float)
    bases = (float(np.linalg.norm(leg.base_point)) for leg in robot.legs)
    reach = max(float(np.linalg.norm(P)), *bases, 0.2)
    direction = np.asarray(CAMERA_DIRECTION) / np.linalg.norm(CAMERA_DIRECTION)
    target = 0.6 * P
    return CameraView(target, target + direction * CAMERA_DISTANCE * reach, CAMERA_FOV)


@dataclass(frozen=True)
class Shape:
    """One visual shape.

    Attributes:
        path: Meshcat path under the robot node.
        geometry: ``"cylinder"`` (along its local z), ``"sphere"``, ``"box"`` or ``"mesh"``.
        size: cylinder (radius, length), sphere (radius,), box (x, y, z) lengths,
            mesh the scale (x, y, z) [m].
        rgba: Colour and opacity, each in [0, 1].
        index: Index in the visual GeometryModel, or -1 for a primitive.
        mesh_file: The mesh file, for ``"mesh"``.
    """

    path: str
    geometry: str
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]
    index: int = -1
    mesh_file: str = ""

    @property
    def color(self) -> int:
        """The colour as 0xRRGGBB."""
        r, g, b = (round(255 * min(max(v, 0.0), 1.0)) for v in self.rgba[:3])
        return (r << 16) | (g << 8) | b


class RobotShapes:
    """The shapes of a robot and their placements at a pose.

    Attributes:
        robot: The robot.
        shapes: The shapes, in drawing order.
        from_urdf: True for the URDF's visuals, False for primitives.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._geom: Any = None
        self._gdata: Any = None
        shapes = self._from_urdf()
        self.from_urdf = bool(shapes)
        self.shapes: tuple[Shape, ...] = tuple(shapes) if shapes else _primitive_shapes(robot)

    def _from_urdf(self) -> list[Shape]:
        robot = self.robot
        dirs = [str(Path(robot.source).resolve().parent)] if Path(robot.source).is_file() else []
        try:
            geom = pin.buildGeomFromUrdfString(
                robot.model, robot.urdf, pin.GeometryType.VISUAL, package_dirs=dirs
            )
        except (ValueError, RuntimeError):
            return []
        shapes: list[Shape] = []
        used: set[str] = set()
        for i, obj in enumerate(geom.geometryObjects):
            shape = _urdf_shape(obj, i, used)
            if shape is not None:
                shapes.append(shape)
                used.add(shape.path)
        self._geom, self._gdata = geom, geom.createData()
        return shapes

    def placements(self, pose: ClosedChainPose) -> list[np.ndarray]:
        """World placement (4, 4, rigid) of each shape's node at ``pose``, in ``shapes`` order."""
        if self.from_urdf:
            model, data = self.robot.model, self.robot.data
            pin.forwardKinematics(model, data, pose.q)
            pin.updateGeometryPlacements(model, data, self._geom, self._gdata)
            return [np.asarray(self._gdata.oMg[s.index].homogeneous) for s in self.shapes]
        return _primitive_placements(self.robot, pose)


def local_transform(shape: Shape) -> np.ndarray:
    """The fixed transform of a shape's ``shape`` child node (4, 4)."""
    if shape.geometry == "cylinder":
        return _Y_TO_Z.copy()
    if shape.geometry == "mesh":
        return np.diag([*shape.size, 1.0])
    return np.eye(4)


def meshcat_object(shape: Shape) -> tuple[Any, Any]:
    """Meshcat geometry and material for ``shape`` (imports meshcat)."""
    import meshcat.geometry as g

    material = g.MeshLambertMaterial(
        color=shape.color, opacity=float(shape.rgba[3]), transparent=bool(shape.rgba[3] < 1.0)
    )
    if shape.geometry == "cylinder":
        return g.Cylinder(height=shape.size[1], radius=shape.size[0]), material
    if shape.geometry == "sphere":
        return g.Sphere(shape.size[0]), material
    if shape.geometry == "box":
        return g.Box(list(shape.size)), material
    loaders = {".stl": g.StlMeshGeometry, ".obj": g.ObjMeshGeometry, ".dae": g.DaeMeshGeometry}
    return loaders[Path(shape.mesh_file).suffix.lower()].from_file(shape.mesh_file), material


def _node_path(link: str, used: set[str]) -> str:
    path = f"parts/{link}"
    for pattern, template in _RULES:
        match = pattern.match(link)
        if match:
            path = template.format(*match.groups())
            break
    base, n = path, 1
    while path in used:
        n += 1
        path = f"{base}_{n}"
    return path


def _urdf_shape(obj: Any, index: int, used: set[str]) -> Shape | None:
    link = re.sub(r"_\d+$", "", obj.name)
    rgba = tuple(float(v) for v in obj.meshColor)
    geometry = obj.geometry
    kind = type(geometry).__name__
    path = _node_path(link, used)
    if kind == "Cylinder":
        size: tuple[float, ...] = (float(geometry.radius), 2.0 * float(geometry.halfLength))
        return Shape(path, "cylinder", size, (rgba[0], rgba[1], rgba[2], rgba[3]), index)
    if kind == "Sphere":
        return Shape(path, "sphere", (float(geometry.radius),), (rgba[0], rgba[1], rgba[2], rgba[3]), index)
    if kind == "Box":
        size = tuple(2.0 * float(v) for v in geometry.halfSide)
        return Shape(path, "box", size, (rgba[0], rgba[1], rgba[2], rgba[3]), index)
    mesh = str(obj.meshPath)
    if Path(mesh).suffix.lower() in _MESH_SUFFIXES and Path(mesh).is_file():
        size = tuple(float(v) for v in obj.meshScale)
        return Shape(path, "mesh", size, (rgba[0], rgba[1], rgba[2], rgba[3]), index, mesh)
    return None


_GREY = (0.55, 0.57, 0.6, 1.0)
_BLUE = (0.2, 0.4, 0.75, 1.0)
_ORANGE = (0.9, 0.55, 0.15, 1.0)
_DARK = (0.25, 0.25, 0.28, 1.0)
_STEEL = (0.8, 0.8, 0.82, 1.0)
_LEG_R = 0.016


def _primitive_shapes(robot: Robot) -> tuple[Shape, ...]:
    rb = max(float(np.linalg.norm(leg.base_point)) for leg in robot.legs)
    rp = max(float(np.linalg.norm(leg.socket_point)) for leg in robot.legs)
    shapes = [
        Shape("base", "cylinder", (rb + 0.03, 0.02), _GREY),
        Shape("passive/column", "cylinder", (1.4 * _LEG_R, 1.0), _ORANGE),
        Shape("platform/disc", "cylinder", (rp + 0.02, 0.02), _BLUE),
    ]
    for leg in robot.legs:
        shapes.append(Shape(f"legs/{leg.name}/housing", "cylinder", (_LEG_R, 1.0), _DARK))
        shapes.append(Shape(f"legs/{leg.name}/rod", "cylinder", (0.6 * _LEG_R, 1.0), _STEEL))
        shapes.append(Shape(f"legs/{leg.name}/socket", "sphere", (1.2 * _LEG_R,), _STEEL))
    return tuple(shapes)


def _primitive_placements(robot: Robot, pose: ClosedChainPose) -> list[np.ndarray]:
    """Placements of the primitives; the unit-length cylinders are stretched along z."""
    P, Q, sockets = socket_points(robot, pose.q_passive)
    out = [_frame(np.zeros(3), np.eye(3), (1.0, 1.0, 1.0)), _between(np.zeros(3), P), _frame(P, Q, (1, 1, 1))]
    for leg, Pi in zip(robot.legs, sockets):
        middle = (leg.base_point + Pi) / 2
        out += [_between(leg.base_point, middle), _between(middle, Pi), _frame(Pi, np.eye(3), (1, 1, 1))]
    return out


def _frame(origin: np.ndarray, R: np.ndarray, scale: tuple[float, float, float]) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = R * np.asarray(scale, dtype=float)
    M[:3, 3] = origin
    return M


def _between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Placement of a unit cylinder (local z) stretched from ``a`` to ``b``."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length if length > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return _frame((a + b) / 2, R, (1.0, 1.0, max(length, 1e-9)))
